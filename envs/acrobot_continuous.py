"""Acrobot with a continuous torque: gymnasium's Acrobot-v1 dynamics and reward, torque in [-1, 1]."""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from .base import ModelEnv
from .batched import KernelModel

__all__ = ["AcrobotContinuousEnv", "AcrobotContinuousModel"]

# gymnasium's AcrobotEnv constants ("book" dynamics)
DT = 0.2
LINK_LENGTH_1 = 1.0
LINK_LENGTH_2 = 1.0
LINK_MASS_1 = 1.0
LINK_MASS_2 = 1.0
LINK_COM_POS_1 = 0.5
LINK_COM_POS_2 = 0.5
LINK_MOI = 1.0
MAX_VEL_1 = 4 * math.pi
MAX_VEL_2 = 9 * math.pi
GRAVITY = 9.8
PI = math.pi
TWO_PI = 2.0 * math.pi


# The constant factors of gymnasium's AcrobotEnv._dsdt (exact in binary for these values):
#   d1 = m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos theta2) + I1 + I2 = D1_0 + D1_1 cos theta2
#   d2 = m2 (lc2^2 + l1 lc2 cos theta2) + I2                       = D2_0 + D2_1 cos theta2
#   phi2 = m2 lc2 g cos(theta1 + theta2 - pi/2)                    = PHI2 cos(...)
#   phi1 = -m2 l1 lc2 (dtheta2^2 + 2 dtheta2 dtheta1) sin theta2 + (m1 lc1 + m2 l1) g cos(theta1 - pi/2) + phi2
#   ddtheta2 = (a + d2/d1 phi1 - m2 l1 lc2 dtheta1^2 sin theta2 - phi2) / (m2 lc2^2 + I2 - d2^2/d1)   (book)
#   ddtheta1 = -(d2 ddtheta2 + phi1) / d1
D1_0 = LINK_MASS_1 * LINK_COM_POS_1**2 + LINK_MASS_2 * (LINK_LENGTH_1**2 + LINK_COM_POS_2**2) + 2 * LINK_MOI
D1_1 = LINK_MASS_2 * 2 * LINK_LENGTH_1 * LINK_COM_POS_2
D2_0 = LINK_MASS_2 * LINK_COM_POS_2**2 + LINK_MOI
D2_1 = LINK_MASS_2 * LINK_LENGTH_1 * LINK_COM_POS_2
PHI2 = LINK_MASS_2 * LINK_COM_POS_2 * GRAVITY
PHI1 = (LINK_MASS_1 * LINK_COM_POS_1 + LINK_MASS_2 * LINK_LENGTH_1) * GRAVITY


def _dsdt(theta1, theta2, dtheta1, dtheta2, a, m):
    """The time derivative of the state under torque ``a`` (gymnasium's ``AcrobotEnv._dsdt``, book)."""
    cos_theta2 = m.cos(theta2)
    sin_theta2 = m.sin(theta2)
    d1 = D1_0 + D1_1 * cos_theta2
    d2 = D2_0 + D2_1 * cos_theta2
    phi2 = PHI2 * m.cos(theta1 + theta2 - PI / 2.0)
    phi1 = -D2_1 * (dtheta2 * dtheta2 + 2 * dtheta2 * dtheta1) * sin_theta2 + PHI1 * m.cos(theta1 - PI / 2) + phi2
    ddtheta2 = (a + d2 / d1 * phi1 - D2_1 * dtheta1 * dtheta1 * sin_theta2 - phi2) / (D2_0 - d2 * d2 / d1)
    ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
    return dtheta1, dtheta2, ddtheta1, ddtheta2


def _rk4(y, a, dt, m):
    """One fourth-order Runge-Kutta step of length ``dt`` (gymnasium's ``rk4`` over ``[0, dt]``)."""
    t1, t2, w1, w2 = y
    half = dt / 2.0
    a1, b1, c1, e1 = _dsdt(t1, t2, w1, w2, a, m)
    a2, b2, c2, e2 = _dsdt(t1 + half * a1, t2 + half * b1, w1 + half * c1, w2 + half * e1, a, m)
    a3, b3, c3, e3 = _dsdt(t1 + half * a2, t2 + half * b2, w1 + half * c2, w2 + half * e2, a, m)
    a4, b4, c4, e4 = _dsdt(t1 + dt * a3, t2 + dt * b3, w1 + dt * c3, w2 + dt * e3, a, m)
    sixth = dt / 6.0
    return (
        t1 + sixth * (a1 + 2 * a2 + 2 * a3 + a4),
        t2 + sixth * (b1 + 2 * b2 + 2 * b3 + b4),
        w1 + sixth * (c1 + 2 * c2 + 2 * c3 + c4),
        w2 + sixth * (e1 + 2 * e2 + 2 * e3 + e4),
    )


class AcrobotContinuousModel(KernelModel):
    """Batched model of :class:`AcrobotContinuousEnv`.

    State, float64: ``(theta1, theta2, dtheta1, dtheta2)`` as in gymnasium's Acrobot.
    :meth:`sample_states` draws the angles uniform on ``[-pi, pi)`` and the angular
    velocities uniform on ``[-4 pi, 4 pi]`` and ``[-9 pi, 9 pi]`` (the velocity bounds).
    This includes terminal states (the tip above the line, about 18% of the samples);
    stepping from them is well defined.
    """

    def __init__(self, max_torque: float = 1.0):
        if not (np.isfinite(max_torque) and max_torque > 0.0):
            raise ValueError(f"max_torque must be a positive number, got {max_torque!r}")
        high = np.array([1.0, 1.0, 1.0, 1.0, MAX_VEL_1, MAX_VEL_2], dtype=np.float32)
        super().__init__(
            observation_space=spaces.Box(-high, high, dtype=np.float32),
            action_space=spaces.Box(-max_torque, max_torque, (1,), np.float32),
            state_dim=4,
        )
        self.max_torque = float(max_torque)

    def transition(self, s, a, m, rng):
        torque = m.clip(a[0], -self.max_torque, self.max_torque)
        theta1, theta2, dtheta1, dtheta2 = _rk4(s, torque, DT, m)
        theta1 = (theta1 + PI) % TWO_PI - PI  # wrap to [-pi, pi)
        theta2 = (theta2 + PI) % TWO_PI - PI
        dtheta1 = m.clip(dtheta1, -MAX_VEL_1, MAX_VEL_1)
        dtheta2 = m.clip(dtheta2, -MAX_VEL_2, MAX_VEL_2)
        # the free end above the line at height 1: -cos(theta1) - cos(theta1 + theta2) > 1
        terminated = -m.cos(theta1) - m.cos(theta2 + theta1) > 1.0
        reward = m.where(terminated, 0.0, -1.0)
        return (theta1, theta2, dtheta1, dtheta2), reward, terminated, None

    def observation(self, s, m):
        theta1, theta2, dtheta1, dtheta2 = s
        return (m.cos(theta1), m.sin(theta1), m.cos(theta2), m.sin(theta2), dtheta1, dtheta2)

    def sample_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        high = np.array([PI, PI, MAX_VEL_1, MAX_VEL_2])
        return rng.uniform(-high, high, (n, 4))

    def states_from_observations(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64).reshape(-1, 6)
        return np.stack(
            [np.arctan2(obs[:, 1], obs[:, 0]), np.arctan2(obs[:, 3], obs[:, 2]), obs[:, 4], obs[:, 5]], axis=1
        )


class AcrobotContinuousEnv(ModelEnv):
    """
    .. rubric:: Description

    Gymnasium's Acrobot-v1 (Sutton 1996; Sutton and Barto's book dynamics) with its
    discrete torque set ``{-1, 0, 1}`` replaced by a continuous torque: two links hang from
    a fixed joint, the joint between them is actuated, and the free end must be swung above
    a line one link length above the fixed joint. Everything else (RK4 integration with
    ``dt = 0.2``, velocity bounds, reward, termination) is Acrobot-v1's.

    .. rubric:: Action Space

    The action is a ``ndarray`` with shape ``(1,)``: the torque on the actuated joint, clipped
    to ``[-max_torque, max_torque]`` (default 1).

    ===  ======  ===  ===
    Num  Action  Min  Max
    ===  ======  ===  ===
    0    torque  -1   1
    ===  ======  ===  ===

    .. rubric:: Observation Space

    As Acrobot-v1, a ``ndarray`` with shape ``(6,)``:

    ===  ==============================  =====  ====
    Num  Observation                     Min    Max
    ===  ==============================  =====  ====
    0    cos(``theta1``)                 -1     1
    1    sin(``theta1``)                 -1     1
    2    cos(``theta2``)                 -1     1
    3    sin(``theta2``)                 -1     1
    4    angular velocity of ``theta1``  -4 pi  4 pi
    5    angular velocity of ``theta2``  -9 pi  9 pi
    ===  ==============================  =====  ====

    ``theta1`` is the first joint's angle (0 pointing down), ``theta2`` the second link's angle
    relative to the first.

    .. rubric:: Rewards

    -1 per step, 0 on the step that reaches the target height (as Acrobot-v1).

    .. rubric:: Starting State

    Each of ``theta1``, ``theta2`` and the two angular velocities uniform in ``[-0.1, 0.1]``.

    .. rubric:: Episode End

    1. Termination: the free end reaches the target height,
       ``-cos(theta1) - cos(theta2 + theta1) > 1``.
    2. Truncation (added by ``gym.make``): 500 steps, Table 1's Max_EPS for training;
       evaluation uses Runout = 500 steps (``sb3_ad3.envs.make_eval_env``).

    .. rubric:: Arguments

    >>> import gymnasium as gym, sb3_ad3
    >>> env = gym.make("AD3/AcrobotContinuous-v0", render_mode="rgb_array")

    - ``max_torque``: the largest torque. Default 1.
    - ``render_mode``: ``"rgb_array"`` or ``"human"``.

    ``env.unwrapped.batched_model()`` is the vectorised model (UAD3, UDDPG).

    .. rubric:: Version History

    * v0: Initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 15}

    def __init__(self, render_mode: str | None = None, max_torque: float = 1.0):
        super().__init__(AcrobotContinuousModel(max_torque), render_mode)

    def _initial_state(self, options: dict | None) -> list[float]:
        return self.np_random.uniform(-0.1, 0.1, 4).tolist()

    def _draw(self, surf, pygame, gfxdraw) -> None:
        size = self.screen_size[0]
        bound = LINK_LENGTH_1 + LINK_LENGTH_2 + 0.2
        scale = size / (bound * 2)
        offset = size / 2
        assert self._state is not None  # render draws only after reset
        theta1, theta2 = self._state[0], self._state[1]
        p1 = (-LINK_LENGTH_1 * math.cos(theta1) * scale, LINK_LENGTH_1 * math.sin(theta1) * scale)
        joints = [(0.0, 0.0), (p1[1], p1[0])]
        thetas = [theta1 - PI / 2, theta1 + theta2 - PI / 2]
        pygame.draw.line(
            surf,
            start_pos=(-2.2 * scale + offset, 1 * scale + offset),
            end_pos=(2.2 * scale + offset, 1 * scale + offset),
            color=(0, 0, 0),
        )
        for (x, y), theta, length in zip(joints, thetas, (LINK_LENGTH_1 * scale, LINK_LENGTH_2 * scale), strict=True):
            x, y = x + offset, y + offset
            left, right, top, bottom = 0, length, 0.1 * scale, -0.1 * scale
            link = []
            for corner in [(left, bottom), (left, top), (right, top), (right, bottom)]:
                corner = pygame.math.Vector2(corner).rotate_rad(theta)
                link.append((corner[0] + x, corner[1] + y))
            gfxdraw.aapolygon(surf, link, (0, 204, 204))
            gfxdraw.filled_polygon(surf, link, (0, 204, 204))
            gfxdraw.aacircle(surf, int(x), int(y), int(0.1 * scale), (204, 204, 0))
            gfxdraw.filled_circle(surf, int(x), int(y), int(0.1 * scale), (204, 204, 0))
