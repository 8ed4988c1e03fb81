"""Batched models of gymnasium's own Pendulum-v1 and MountainCarContinuous-v0.

The dynamics are gymnasium's (``gymnasium/envs/classic_control/pendulum.py`` and
``continuous_mountain_car.py``) rewritten over state columns; the tests check them against
gymnasium's ``step`` itself. Importing this module registers them for
:func:`~sb3_ad3.envs.batched.get_batched_model`, keyed by gymnasium's env classes.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces
from gymnasium.envs.classic_control.continuous_mountain_car import Continuous_MountainCarEnv
from gymnasium.envs.classic_control.pendulum import PendulumEnv

from .batched import KernelModel, register_batched_model

__all__ = ["ContinuousMountainCarModel", "PendulumModel"]


class PendulumModel(KernelModel):
    """Batched model of gymnasium's ``PendulumEnv`` (Pendulum-v1).

    State ``(theta, theta_dot)``, float64, as ``PendulumEnv.state`` (``theta`` is not
    wrapped, as in gymnasium; 0 is upright). Observation ``(cos theta, sin theta, theta_dot)``.
    :meth:`sample_states` draws ``theta`` uniform on ``[-pi, pi)`` and ``theta_dot`` uniform
    on ``[-max_speed, max_speed]`` (= ``[-8, 8]``); :meth:`states_from_observations` returns
    ``theta`` in ``(-pi, pi]``, which the dynamics cannot tell from ``theta + 2 k pi``.
    """

    def __init__(
        self,
        g: float = 10.0,
        max_speed: float = 8.0,
        max_torque: float = 2.0,
        dt: float = 0.05,
        m: float = 1.0,
        l: float = 1.0,  # noqa: E741 (gymnasium's name)
    ):
        high = np.array([1.0, 1.0, max_speed], dtype=np.float32)
        super().__init__(
            observation_space=spaces.Box(-high, high, dtype=np.float32),
            action_space=spaces.Box(-max_torque, max_torque, (1,), np.float32),
            state_dim=2,
        )
        self.g, self.max_speed, self.max_torque = float(g), float(max_speed), float(max_torque)
        self.dt, self.m, self.l = float(dt), float(m), float(l)

    @classmethod
    def from_env(cls, env: PendulumEnv) -> PendulumModel:
        return cls(g=env.g, max_speed=env.max_speed, max_torque=env.max_torque, dt=env.dt, m=env.m, l=env.l)

    def transition(self, s, a, m, rng):
        th, thdot = s
        g, mass, length, dt = self.g, self.m, self.l, self.dt
        u = m.clip(a[0], -self.max_torque, self.max_torque)
        normalized = (th + math.pi) % (2 * math.pi) - math.pi
        costs = normalized**2 + 0.1 * thdot**2 + 0.001 * (u**2)
        newthdot = thdot + (3 * g / (2 * length) * m.sin(th) + 3.0 / (mass * length**2) * u) * dt
        newthdot = m.clip(newthdot, -self.max_speed, self.max_speed)
        newth = th + newthdot * dt
        return (newth, newthdot), -costs, False, None

    def observation(self, s, m):
        th, thdot = s
        return (m.cos(th), m.sin(th), thdot)

    def sample_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform([-math.pi, -self.max_speed], [math.pi, self.max_speed], (n, 2))

    def states_from_observations(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64).reshape(-1, 3)
        return np.stack([np.arctan2(obs[:, 1], obs[:, 0]), obs[:, 2]], axis=1)


class ContinuousMountainCarModel(KernelModel):
    """Batched model of gymnasium's ``Continuous_MountainCarEnv`` (MountainCarContinuous-v0).

    State ``(position, velocity)``, float64 (gymnasium stores it as float32 after each step);
    the observation is the state. :meth:`sample_states` draws both uniform over the
    observation bounds, ``[-1.2, 0.6] x [-0.07, 0.07]``. Note that this includes terminal
    states, ``position >= 0.45`` and ``velocity >= goal_velocity`` (about 4% of the samples
    for ``goal_velocity = 0``), which an episode never acts from; stepping from them is well
    defined. The action penalty uses the unclipped action, as gymnasium's does.
    """

    def __init__(
        self,
        goal_velocity: float = 0.0,
        min_action: float = -1.0,
        max_action: float = 1.0,
        min_position: float = -1.2,
        max_position: float = 0.6,
        max_speed: float = 0.07,
        goal_position: float = 0.45,
        power: float = 0.0015,
    ):
        super().__init__(
            observation_space=spaces.Box(
                np.array([min_position, -max_speed], dtype=np.float32),
                np.array([max_position, max_speed], dtype=np.float32),
                dtype=np.float32,
            ),
            action_space=spaces.Box(min_action, max_action, (1,), np.float32),
            state_dim=2,
        )
        self.goal_velocity = float(goal_velocity)
        self.min_action, self.max_action = float(min_action), float(max_action)
        self.min_position, self.max_position = float(min_position), float(max_position)
        self.max_speed, self.goal_position, self.power = float(max_speed), float(goal_position), float(power)

    @classmethod
    def from_env(cls, env: Continuous_MountainCarEnv) -> ContinuousMountainCarModel:
        return cls(
            goal_velocity=env.goal_velocity,
            min_action=env.min_action,
            max_action=env.max_action,
            min_position=env.min_position,
            max_position=env.max_position,
            max_speed=env.max_speed,
            goal_position=env.goal_position,
            power=env.power,
        )

    def transition(self, s, a, m, rng):
        position, velocity = s
        force = m.clip(a[0], self.min_action, self.max_action)
        velocity = velocity + force * self.power - 0.0025 * m.cos(3 * position)
        velocity = m.clip(velocity, -self.max_speed, self.max_speed)
        position = m.clip(position + velocity, self.min_position, self.max_position)
        # an inelastic collision with the left wall
        velocity = m.where((position == self.min_position) & (velocity < 0), 0.0, velocity)
        terminated = (position >= self.goal_position) & (velocity >= self.goal_velocity)
        reward = m.where(terminated, 100.0, 0.0) - a[0] ** 2 * 0.1
        return (position, velocity), reward, terminated, None

    def observation(self, s, m):
        return (s[0], s[1])

    def sample_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform([self.min_position, -self.max_speed], [self.max_position, self.max_speed], (n, 2))

    def states_from_observations(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(obs, dtype=np.float64).reshape(-1, 2).copy()


register_batched_model(PendulumEnv, PendulumModel.from_env)
register_batched_model(Continuous_MountainCarEnv, ContinuousMountainCarModel.from_env)
