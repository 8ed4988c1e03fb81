"""CartPole with a continuous force and the paper's revised reward (distance and average velocity)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces

from .base import ModelEnv
from .batched import KernelModel

__all__ = ["CartPoleContinuousEnv", "CartPoleContinuousModel"]

GRAVITY = 9.8
MASS_CART = 1.0
MASS_POLE = 0.1
TOTAL_MASS = MASS_CART + MASS_POLE
LENGTH = 0.5  # half the pole's length
POLEMASS_LENGTH = MASS_POLE * LENGTH
TAU = 0.02  # seconds between state updates
THETA_THRESHOLD = 12 * 2 * math.pi / 360
X_THRESHOLD = 2.4
START_HIGH = 0.05  # reset draws each of x, x_dot, theta, theta_dot uniform in [-0.05, 0.05]
RUNOUT = 1000  # Table 1's Runout: steps of an evaluation episode (sb3_ad3.envs.EVAL_MAX_EPISODE_STEPS)
# sample_states' box holds every non-terminal state an episode can reach (searched with aggressive
# controllers over 1000 steps: |x_dot| up to 6.4 m/s, |theta_dot| up to 3.6 rad/s, average speed
# |x - x0| / (t tau) up to 1.6 m/s; theta_dot is also bounded by |thetaacc| <= 18.3 rad/s^2 over the
# 24 degrees the pole can sweep, about 4.1 rad/s with Euler's steps)
SAMPLE_SPEED = 2.0  # |x - x0| <= 2 m/s * elapsed time
SAMPLE_X_DOT = 7.0  # |x_dot| <= 7 m/s
SAMPLE_THETA_DOT = 4.5  # |theta_dot| <= 4.5 rad/s


def _check_cartpole_args(force_mag, distance_weight, velocity_weight, sample_max_steps):
    if not (np.isfinite(force_mag) and force_mag > 0.0):
        raise ValueError(f"force_mag must be a positive number, got {force_mag!r}")
    for name, value in (("distance_weight", distance_weight), ("velocity_weight", velocity_weight)):
        if not np.isfinite(value):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
    if (
        isinstance(sample_max_steps, bool)
        or not isinstance(sample_max_steps, (int, np.integer))
        or sample_max_steps < 1
    ):
        raise ValueError(f"sample_max_steps must be a positive integer, got {sample_max_steps!r}")


class CartPoleContinuousModel(KernelModel):
    """Batched model of :class:`CartPoleContinuousEnv` (same arguments).

    State, float64, 6 numbers: ``(x, x_dot, theta, theta_dot, x0, t)``, the classic four,
    the cart's start position ``x0`` and the elapsed steps ``t`` (what the distance and the
    average velocity need, so the reward is a function of the state).

    :meth:`sample_states` draws ``t`` uniform on ``{0, ..., sample_max_steps - 1}`` (default
    Runout = 1000: every step at which an evaluation episode acts), ``x0`` uniform on
    ``[-0.05, 0.05]`` (as ``reset``), ``x`` uniform on the positions the cart can reach from
    ``x0`` in ``t`` steps at 2 m/s, within the track (``[x0 - 2 t tau, x0 + 2 t tau]``
    intersected with ``[-2.4, 2.4]``), ``x_dot`` uniform on ``[-7, 7]`` m/s, ``theta_dot``
    uniform on ``[-4.5, 4.5]`` rad/s and ``theta`` uniform on ``[-12, 12]`` degrees: a box of
    non-terminal states holding every one that an episode of up to 1000 steps reaches (the
    fastest found: 6.4 m/s, 3.6 rad/s, an average speed of 1.6 m/s).
    """

    def __init__(
        self,
        force_mag: float = 10.0,
        distance_weight: float = 1.0,
        velocity_weight: float = 1.0,
        sample_max_steps: int = RUNOUT,
    ):
        _check_cartpole_args(force_mag, distance_weight, velocity_weight, sample_max_steps)
        high = np.array([2 * X_THRESHOLD, np.inf, 2 * THETA_THRESHOLD, np.inf, np.inf, np.inf], dtype=np.float32)
        low = -high
        low[-1] = 0.0
        super().__init__(
            observation_space=spaces.Box(low, high, dtype=np.float32),
            action_space=spaces.Box(-force_mag, force_mag, (1,), np.float32),
            state_dim=6,
        )
        self.force_mag = float(force_mag)
        self.distance_weight = float(distance_weight)
        self.velocity_weight = float(velocity_weight)
        self.sample_max_steps = int(sample_max_steps)

    def transition(self, s, a, m, rng):
        x, x_dot, theta, theta_dot, x0, t = s
        force = m.clip(a[0], -self.force_mag, self.force_mag)
        costheta = m.cos(theta)
        sintheta = m.sin(theta)
        # gymnasium's CartPole-v1 dynamics (Euler integration)
        temp = (force + POLEMASS_LENGTH * (theta_dot * theta_dot) * sintheta) / TOTAL_MASS
        thetaacc = (GRAVITY * sintheta - costheta * temp) / (
            LENGTH * (4.0 / 3.0 - MASS_POLE * (costheta * costheta) / TOTAL_MASS)
        )
        xacc = temp - POLEMASS_LENGTH * thetaacc * costheta / TOTAL_MASS
        x = x + TAU * x_dot
        x_dot = x_dot + TAU * xacc
        theta = theta + TAU * theta_dot
        theta_dot = theta_dot + TAU * thetaacc
        t = t + 1.0
        terminated = (x < -X_THRESHOLD) | (x > X_THRESHOLD) | (theta < -THETA_THRESHOLD) | (theta > THETA_THRESHOLD)
        # the paper's revised reward: CartPole's +1 plus the distance and the average velocity
        distance = abs(x - x0)
        average_velocity = distance / (t * TAU)
        reward = 1.0 + self.distance_weight * distance + self.velocity_weight * average_velocity
        return (x, x_dot, theta, theta_dot, x0, t), reward, terminated, (distance, average_velocity)

    def observation(self, s, m):
        x, x_dot, theta, theta_dot, x0, t = s
        return (x, x_dot, theta, theta_dot, x - x0, t * TAU)

    def sample_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        states = np.empty((n, 6))
        t = rng.integers(self.sample_max_steps, size=n).astype(np.float64)
        x0 = rng.uniform(-START_HIGH, START_HIGH, n)
        reach = SAMPLE_SPEED * TAU * t
        low = np.maximum(x0 - reach, -X_THRESHOLD)
        high = np.minimum(x0 + reach, X_THRESHOLD)
        states[:, 0] = low + (high - low) * rng.random(n)
        states[:, 1] = rng.uniform(-SAMPLE_X_DOT, SAMPLE_X_DOT, n)
        states[:, 2] = rng.uniform(-THETA_THRESHOLD, THETA_THRESHOLD, n)
        states[:, 3] = rng.uniform(-SAMPLE_THETA_DOT, SAMPLE_THETA_DOT, n)
        states[:, 4] = x0
        states[:, 5] = t
        return states

    def states_from_observations(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64).reshape(-1, 6)
        states = obs.copy()
        states[:, 4] = obs[:, 0] - obs[:, 4]
        states[:, 5] = np.rint(obs[:, 5] / TAU)
        return states


class CartPoleContinuousEnv(ModelEnv):
    """
    .. rubric:: Description

    Gymnasium's CartPole (Barto, Sutton and Anderson's cart-pole) with a continuous force
    and the revised reward of "Deep Reinforcement Learning with Adaptive Combined Critics":
    "the distance and average velocity of the cart are added to the rewards to stimulate the
    cart to go farther and faster", so balancing in place is not enough. The dynamics are
    CartPole-v1's (Euler integration, ``tau = 0.02`` s), with the force taken from the action.

    .. rubric:: Action Space

    The action is a ``ndarray`` with shape ``(1,)``: the force pushing the cart, in newtons,
    clipped to ``[-force_mag, force_mag]`` (default 10, CartPole's push).

    ===  ======  ==========  =========
    Num  Action  Min         Max
    ===  ======  ==========  =========
    0    force   -force_mag  force_mag
    ===  ======  ==========  =========

    .. rubric:: Observation Space

    The observation is a ``ndarray`` with shape ``(6,)``: CartPole's four, then what the reward
    needs to be a function of the observation (so it is Markov):

    ===  ======================================  ======  =====
    Num  Observation                             Min     Max
    ===  ======================================  ======  =====
    0    cart position ``x``                     -4.8    4.8
    1    cart velocity                           -Inf    Inf
    2    pole angle (rad)                        -0.419  0.419
    3    pole angular velocity                   -Inf    Inf
    4    displacement ``x - x0`` from the start  -Inf    Inf
    5    elapsed time ``t * tau`` (s)            0       Inf
    ===  ======================================  ======  =====

    .. rubric:: Rewards

    After each step, with ``t`` the steps taken so far in the episode and ``x0`` the start:

    ``reward = 1 + distance_weight * distance + velocity_weight * average_velocity``

    where ``distance = |x - x0|`` and ``average_velocity = distance / (t * tau)`` (the mean speed
    away from the start). The weights default to 1 (the paper does not give them). ``info``
    carries ``distance`` and ``average_velocity`` (the paper's Fig. 4(b)-(c)).

    .. rubric:: Starting State

    ``x``, ``x_dot``, ``theta``, ``theta_dot`` uniform in ``[-0.05, 0.05]`` (as CartPole-v1); ``x0 = x``,
    ``t = 0``.

    .. rubric:: Episode End

    1. Termination: ``|theta| > 12`` degrees or ``|x| > 2.4`` (as CartPole-v1).
    2. Truncation (added by ``gym.make``): 500 steps, Table 1's Max_EPS for training;
       evaluation uses Runout = 1000 steps (``sb3_ad3.envs.make_eval_env``).

    .. rubric:: Arguments

    >>> import gymnasium as gym, sb3_ad3
    >>> env = gym.make("AD3/CartPoleContinuous-v0", distance_weight=1.0, velocity_weight=1.0)

    - ``force_mag``: the largest force (N). Default 10.
    - ``distance_weight``, ``velocity_weight``: the reward's weights. Default 1 each.
    - ``sample_max_steps``: the elapsed steps of the batched model's sampled states are below
      it. Default 1000 (Runout, the evaluation horizon: UAD3 and UDDPG learn on every state
      an evaluation episode acts in).
    - ``render_mode``: ``"rgb_array"`` or ``"human"``.

    ``env.unwrapped.batched_model()`` is the vectorised model (UAD3, UDDPG).

    .. rubric:: Version History

    * v0: Initial version. (The batched model's sampler, not the environment, later grew to
      the evaluation horizon and the reachable velocities: t below 1000 steps instead of 500,
      ``|x_dot| <= 7`` and ``|theta_dot| <= 4.5`` instead of 2. ``step`` and ``reset`` are unchanged.)
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}
    screen_size = (600, 400)

    def __init__(
        self,
        render_mode: str | None = None,
        force_mag: float = 10.0,
        distance_weight: float = 1.0,
        velocity_weight: float = 1.0,
        sample_max_steps: int = RUNOUT,
    ):
        super().__init__(
            CartPoleContinuousModel(force_mag, distance_weight, velocity_weight, sample_max_steps), render_mode
        )

    def _initial_state(self, options: dict | None) -> list[float]:
        x, x_dot, theta, theta_dot = self.np_random.uniform(-START_HIGH, START_HIGH, 4).tolist()
        return [x, x_dot, theta, theta_dot, x, 0.0]

    def _info(self, extra: Any) -> dict[str, Any]:
        distance, average_velocity = extra
        return {"distance": distance, "average_velocity": average_velocity}

    def _draw(self, surf, pygame, gfxdraw) -> None:
        width = self.screen_size[0]
        world_width = 2 * X_THRESHOLD * 1.1
        scale = width / world_width
        pole_width, pole_len = 10.0, scale * 2 * LENGTH
        cart_width, cart_height = 50.0, 30.0
        assert self._state is not None  # render draws only after reset
        x, _, theta, _, x0, _ = self._state
        cart_y = 100
        cart_x = x * scale + width / 2.0
        left, right, top, bottom = -cart_width / 2, cart_width / 2, cart_height / 2, -cart_height / 2
        gfxdraw.hline(surf, 0, width, cart_y, (0, 0, 0))  # the track
        start_x = int(x0 * scale + width / 2.0)
        gfxdraw.vline(surf, start_x, cart_y - 12, cart_y, (40, 160, 60))  # the start
        cart = [
            (left + cart_x, bottom + cart_y),
            (left + cart_x, top + cart_y),
            (right + cart_x, top + cart_y),
            (right + cart_x, bottom + cart_y),
        ]
        gfxdraw.aapolygon(surf, cart, (0, 0, 0))
        gfxdraw.filled_polygon(surf, cart, (0, 0, 0))
        axle = cart_height / 4.0
        left, right, top, bottom = -pole_width / 2, pole_width / 2, pole_len - pole_width / 2, -pole_width / 2
        pole = []
        for corner in [(left, bottom), (left, top), (right, top), (right, bottom)]:
            corner = pygame.math.Vector2(corner).rotate_rad(-theta)
            pole.append((corner[0] + cart_x, corner[1] + cart_y + axle))
        gfxdraw.aapolygon(surf, pole, (202, 152, 101))
        gfxdraw.filled_polygon(surf, pole, (202, 152, 101))
        gfxdraw.aacircle(surf, int(cart_x), int(cart_y + axle), int(pole_width / 2), (129, 132, 203))
        gfxdraw.filled_circle(surf, int(cart_x), int(cart_y + axle), int(pole_width / 2), (129, 132, 203))
