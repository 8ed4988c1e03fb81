"""What this package's environments share: one state stepped by its model's kernel, and drawing."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.error import DependencyNotInstalled, ResetNeeded

from .batched import KernelModel

__all__ = ["ModelEnv"]

WHITE = (255, 255, 255)


def _import_pygame():
    try:
        import pygame
        from pygame import gfxdraw
    except ImportError as e:
        raise DependencyNotInstalled('pygame is not installed, run `pip install "gymnasium[classic-control]"`') from e
    return pygame, gfxdraw


class ModelEnv(gym.Env):
    """A gymnasium environment whose ``step`` is its :class:`~sb3_ad3.envs.batched.KernelModel`'s kernel.

    The state is held as a list of Python floats (``env.state`` gives and takes it as a
    float64 array); ``step`` runs the model's kernel on it, so ``batched_model().step``
    from a state and the env's own ``step`` from that state are the same computation.
    Subclasses set ``self.model`` and implement ``_initial_state`` and ``_draw``.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 30}
    screen_size: tuple[int, int] = (500, 500)

    def __init__(self, model: KernelModel, render_mode: str | None = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.model = model
        self.observation_space = model.observation_space
        self.action_space = model.action_space
        self.render_mode = render_mode
        self._state: Sequence[float] | None = None
        self.screen = None
        self.clock = None

    # -- the model --------------------------------------------------------------------------
    def batched_model(self) -> KernelModel:
        """The vectorised model of this very instance (same constructor arguments, same kernel)."""
        return self.model

    @property
    def state(self) -> np.ndarray | None:
        """The current state, a float64 array of shape ``(state_dim,)`` (``None`` before ``reset``)."""
        return None if self._state is None else np.array(self._state, dtype=np.float64)

    @state.setter
    def state(self, value: Any) -> None:
        value = np.asarray(value, dtype=np.float64)
        if value.shape != (self.model.state_dim,):
            raise ValueError(f"state must have shape ({self.model.state_dim},), got {value.shape}")
        self._state = self.model.check_states(value[None])[0].tolist()

    # -- gymnasium API ---------------------------------------------------------------------
    def _initial_state(self, options: dict | None) -> list[float]:
        raise NotImplementedError

    def _info(self, extra: Any) -> dict[str, Any]:
        return {}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Gymnasium's ``reset``: seeds ``np_random`` if ``seed`` is given, draws the initial state and
        returns ``(observation, {})``."""
        super().reset(seed=seed)
        self._state = [float(v) for v in self._initial_state(options)]
        if self.render_mode == "human":
            self.render()
        return self.model.observe_one(self._state), {}

    def step(self, action):
        """Gymnasium's ``step``: the model's kernel on the current state and ``action``, returning
        ``(observation, reward, terminated, truncated, info)``; ``truncated`` is always ``False`` (the
        ``TimeLimit`` that ``gym.make`` adds truncates). Before the first ``reset``: ``ResetNeeded``."""
        if self._state is None:
            raise ResetNeeded("Call reset before step")
        action = self.model.check_action(action)
        self._state, obs, reward, terminated, extra = self.model.step_one(self._state, action, self.np_random)
        if self.render_mode == "human":
            self.render()
        # truncation is left to the TimeLimit wrapper added by gym.make
        return obs, reward, terminated, False, self._info(extra)

    # -- drawing ---------------------------------------------------------------------------
    def _draw(self, surf, pygame, gfxdraw) -> None:
        """Paint the current state on ``surf`` in y-up pixel coordinates (flipped afterwards)."""
        raise NotImplementedError

    def render(self):
        if self.render_mode is None:
            assert self.spec is not None
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                "You can specify the render_mode at initialization, "
                f'e.g. gym.make("{self.spec.id}", render_mode="rgb_array")'
            )
            return None
        if self._state is None:
            return None
        pygame, gfxdraw = _import_pygame()
        if self.screen is None:
            if self.render_mode == "human":
                pygame.display.init()
                self.screen = pygame.display.set_mode(self.screen_size)
            else:  # "rgb_array": an off-screen surface needs no display
                self.screen = pygame.Surface(self.screen_size)
        if self.clock is None:
            self.clock = pygame.time.Clock()

        surf = pygame.Surface(self.screen_size)
        surf.fill(WHITE)
        self._draw(surf, pygame, gfxdraw)
        surf = pygame.transform.flip(surf, False, True)
        self.screen.blit(surf, (0, 0))
        if self.render_mode == "human":
            pygame.event.pump()
            self.clock.tick(self.metadata["render_fps"])
            pygame.display.flip()
            return None
        return np.transpose(np.array(pygame.surfarray.pixels3d(self.screen)), axes=(1, 0, 2))

    def close(self):
        if self.screen is not None:
            import pygame

            if self.render_mode == "human":
                pygame.display.quit()
                pygame.quit()
            self.screen = None
