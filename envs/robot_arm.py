"""The robot arm of the paper (Fig. 1b, 3): hold the finger in a randomly moving goal box."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
from gymnasium import spaces

from .base import ModelEnv
from .batched import ARRAY, SCALAR, KernelModel

__all__ = ["RobotArmEnv", "RobotArmModel"]

REACH = 1.0  # total length of the arm; the base is at the origin of the square [-1, 1]^2
GOAL_RANGE = 0.7  # the goal box's centre stays in [-GOAL_RANGE, GOAL_RANGE]^2, always reachable
MIN_SECTIONS, MAX_SECTIONS = 2, 7
#: the goal box's side in ``AD3/RobotArm{n}-v1``: the public robot-arm tutorial's (40 px for a reach of 200 px), whose
#: Table 1 column (200 steps per episode, memory 30,000) the paper's is; the paper gives none. v0 has 0.1 (ours).
TUTORIAL_BOX_SIZE = 0.2
TWO_PI = 2.0 * math.pi


def wrap_angle(x):
    """Angle in ``[-pi, pi)`` (floats or arrays: Python and numpy ``%`` agree)."""
    return (x + math.pi) % TWO_PI - math.pi


def _check_arm_args(sections, max_rotation, goal_speed, box_size, hold_steps):
    if (
        isinstance(sections, bool)
        or not isinstance(sections, (int, np.integer))
        or not MIN_SECTIONS <= sections <= MAX_SECTIONS
    ):
        raise ValueError(f"sections must be an integer in {MIN_SECTIONS}..{MAX_SECTIONS}, got {sections!r}")
    if not (np.isfinite(max_rotation) and 0.0 < max_rotation <= math.pi):
        raise ValueError(f"max_rotation (radians per step) must be in (0, pi], got {max_rotation!r}")
    if not (np.isfinite(goal_speed) and 0.0 <= goal_speed <= 1.0):
        raise ValueError(f"goal_speed must be in [0, 1], got {goal_speed!r}")
    if not (np.isfinite(box_size) and 0.0 < box_size <= 1.0):
        raise ValueError(f"box_size must be in (0, 1], got {box_size!r}")
    if isinstance(hold_steps, bool) or not isinstance(hold_steps, (int, np.integer)) or hold_steps < 1:
        raise ValueError(f"hold_steps must be a positive integer, got {hold_steps!r}")


class RobotArmModel(KernelModel):
    """Batched model of :class:`RobotArmEnv` (same arguments).

    State, float64, ``sections + 3`` numbers: the joint angles ``q_1 .. q_n`` (each relative
    to the previous section, in ``[-pi, pi)``), the goal box's centre ``(g_x, g_y)`` and the
    in-box counter ``c`` (consecutive steps the finger has been in the box).

    :meth:`sample_states` draws ``q`` uniform on ``[-pi, pi)^n`` and the goal uniform on
    ``[-0.7, 0.7]^2`` (as ``reset`` does); the counter is 0 when the finger is outside the
    box and uniform on ``{0, ..., hold_steps - 1}`` when it is inside (the states an episode
    can be in before success).

    The goal's random move comes from the ``rng`` given to :meth:`step` (the environment
    passes its ``np_random``), else from the model's own ``rng``.
    """

    def __init__(
        self,
        sections: int = 2,
        max_rotation: float = 0.1,
        goal_speed: float = 0.01,
        box_size: float = 0.1,
        hold_steps: int = 50,
    ):
        _check_arm_args(sections, max_rotation, goal_speed, box_size, hold_steps)
        n = int(sections)
        # per section: joint position (|.| <= REACH), joint minus goal (|.| <= REACH + GOAL_RANGE); counter
        high = np.array([REACH, REACH, REACH + GOAL_RANGE, REACH + GOAL_RANGE] * n + [1.0], dtype=np.float32)
        low = np.array([-REACH, -REACH, -REACH - GOAL_RANGE, -REACH - GOAL_RANGE] * n + [0.0], dtype=np.float32)
        super().__init__(
            observation_space=spaces.Box(low, high, dtype=np.float32),
            action_space=spaces.Box(-1.0, 1.0, (n,), np.float32),
            state_dim=n + 3,
        )
        self.sections = n
        self.section_length = REACH / n
        self.max_rotation = float(max_rotation)
        self.goal_speed = float(goal_speed)
        self.box_size = float(box_size)
        self.hold_steps = int(hold_steps)

    def joints(self, q, m):
        """Positions ``[(x_1, y_1), ..., (x_n, y_n)]`` of the sections' ends (the last is the finger)."""
        cos, sin, length = m.cos, m.sin, self.section_length
        angle = x = y = 0.0
        points = []
        for qi in q:
            angle = angle + qi  # the section's absolute angle
            x = x + length * cos(angle)
            y = y + length * sin(angle)
            points.append((x, y))
        return points

    def transition(self, s, a, m, rng):
        n, clip, turn = self.sections, m.clip, self.max_rotation
        # each joint turns by its action (in units of max_rotation); angles wrapped to [-pi, pi)
        q = [(s[i] + turn * clip(a[i], -1.0, 1.0) + math.pi) % TWO_PI - math.pi for i in range(n)]
        # the goal box moves by a random step uniform in [-goal_speed, goal_speed]^2, within reach
        ux, uy = m.random(rng, 2, like=s[0])
        gx = clip(s[n] + self.goal_speed * (2.0 * ux - 1.0), -GOAL_RANGE, GOAL_RANGE)
        gy = clip(s[n + 1] + self.goal_speed * (2.0 * uy - 1.0), -GOAL_RANGE, GOAL_RANGE)
        fx, fy = self.joints(q, m)[-1]  # the finger
        half = 0.5 * self.box_size
        in_box = (abs(fx - gx) <= half) & (abs(fy - gy) <= half)
        counter = m.where(in_box, s[n + 2] + 1.0, 0.0)
        reward = m.where(in_box, 1.0, -m.hypot(fx - gx, fy - gy))
        success = counter >= self.hold_steps
        return (*q, gx, gy, counter), reward, success, (in_box, success)

    def observation(self, s, m):
        n, cos, sin, length = self.sections, m.cos, m.sin, self.section_length
        gx, gy = s[n], s[n + 1]
        angle = x = y = 0.0
        columns = []
        for i in range(n):  # joints() inlined: this runs on every step of the env
            angle = angle + s[i]
            x = x + length * cos(angle)
            y = y + length * sin(angle)
            columns += (x, y, x - gx, y - gy)
        columns.append(s[n + 2] / self.hold_steps)
        return columns

    def sample_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        k = self.sections
        states = np.empty((n, k + 3))
        states[:, :k] = rng.uniform(-math.pi, math.pi, (n, k))
        states[:, k : k + 2] = rng.uniform(-GOAL_RANGE, GOAL_RANGE, (n, 2))
        counters = rng.integers(self.hold_steps, size=n)
        finger = self.joints(list(states[:, :k].T), ARRAY)[-1]
        half = 0.5 * self.box_size
        in_box = (np.abs(finger[0] - states[:, k]) <= half) & (np.abs(finger[1] - states[:, k + 1]) <= half)
        states[:, k + 2] = np.where(in_box, counters, 0)
        return states

    def states_from_observations(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64).reshape(-1, self.obs_dim)
        k = self.sections
        points = obs[:, : 4 * k].reshape(-1, k, 4)
        positions = points[:, :, :2]
        deltas = np.diff(positions, axis=1, prepend=0.0)  # each section as a vector
        absolute = np.arctan2(deltas[:, :, 1], deltas[:, :, 0])
        states = np.empty((len(obs), k + 3))
        states[:, :k] = wrap_angle(np.diff(absolute, axis=1, prepend=0.0))
        states[:, k : k + 2] = (positions - points[:, :, 2:]).mean(axis=1)  # goal = joint - relative
        states[:, k + 2] = np.rint(obs[:, -1] * self.hold_steps)
        return states


class RobotArmEnv(ModelEnv):
    """
    .. rubric:: Description

    The robot arm of "Deep Reinforcement Learning with Adaptive Combined Critics" (Fig. 1b,
    3), a move-and-grasp task. A planar arm of ``sections`` equal sections (2 to 7, total
    length 1) turns about a fixed base at the centre of the square ``[-1, 1]^2``. Its end,
    the *finger*, must get into the yellow goal box and stay there while the box moves
    randomly, for ``hold_steps`` consecutive steps.

    .. rubric:: Action Space

    The action is a ``ndarray`` with shape ``(sections,)``: the rotation of each section's
    joint this step, in units of ``max_rotation`` radians (default 0.1), clipped to ``[-1, 1]``.

    ===  ===========================  ===  ===
    Num  Action                       Min  Max
    ===  ===========================  ===  ===
    i    rotation of joint ``i + 1``  -1   1
    ===  ===========================  ===  ===

    .. rubric:: Observation Space

    The observation is a ``ndarray`` with shape ``(4 * sections + 1,)``: four numbers per
    section, the 2-D position of its end joint and that position relative to the goal
    box's centre, then the in-box counter, which makes it Markov (the joint angles, the
    goal and the counter can all be recovered from it):

    ==========  =================================  ====  ===
    Num         Observation                        Min   Max
    ==========  =================================  ====  ===
    4i          x of the end of section ``i + 1``  -1    1
    4i + 1      y of the end of section ``i + 1``  -1    1
    4i + 2      that x minus the goal's x          -1.7  1.7
    4i + 3      that y minus the goal's y          -1.7  1.7
    4 sections  in-box counter / ``hold_steps``    0     1
    ==========  =================================  ====  ===

    The end of the last section is the finger.

    .. rubric:: Rewards

    1 when the finger is inside the goal box (a square of side ``box_size``: 0.2 in v1, 0.1 in v0),
    otherwise minus the distance from the finger to the box's centre.

    .. rubric:: Transition

    Each joint angle turns by its action times ``max_rotation`` (angles relative to the
    previous section, wrapped to ``[-pi, pi)``). The box's centre then moves by a random
    step uniform in ``[-goal_speed, goal_speed]^2`` (default 0.01), drawn from the env's
    ``np_random``, and is clipped to ``[-0.7, 0.7]^2``, which the arm can always reach. The
    counter counts the consecutive steps ending with the finger in the box (0 outside).

    .. rubric:: Starting State

    Joint angles uniform in ``[-pi, pi)``, the box's centre uniform in ``[-0.7, 0.7]^2``,
    counter 0.

    .. rubric:: Episode End

    1. Termination (success): the finger has been in the box for ``hold_steps``
       consecutive steps (default 50).
    2. Truncation (added by ``gym.make``): 200 steps, Table 1's Max_EPS for training;
       evaluation uses Runout = 100 steps (``sb3_ad3.envs.make_eval_env``).

    .. rubric:: Arguments

    >>> import gymnasium as gym, sb3_ad3
    >>> env = gym.make("AD3/RobotArm7-v1", render_mode="rgb_array", hold_steps=50)

    - ``sections``: 2 to 7 (``AD3/RobotArm2-v1`` ... ``AD3/RobotArm7-v1``).
    - ``max_rotation``: radians per step of a full action, in (0, pi]. Default 0.1.
    - ``goal_speed``: the largest random move of the box per step and axis. Default 0.01.
    - ``box_size``: side of the goal box. Default 0.1 (v0's); v1 registers 0.2, the tutorial's.
    - ``hold_steps``: consecutive steps in the box needed to succeed. Default 50.
    - ``render_mode``: ``"rgb_array"`` or ``"human"``.

    ``info`` holds ``in_box`` and ``is_success``. ``env.unwrapped.batched_model()`` is the
    vectorised model (UAD3, UDDPG).

    .. rubric:: Version History

    * v1: the goal box of side 0.2 of the reach (``box_size=0.2``), that of the public robot-arm tutorial
      whose Table 1 column (200 steps per episode, memory 30,000) the paper uses; the paper gives no size.
      Everything else, the reward among it, is v0's.
    * v0: Initial version (``box_size=0.1``, our choice, unsourced).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 30}

    model: RobotArmModel

    def __init__(
        self,
        render_mode: str | None = None,
        sections: int = 2,
        max_rotation: float = 0.1,
        goal_speed: float = 0.01,
        box_size: float = 0.1,
        hold_steps: int = 50,
    ):
        super().__init__(RobotArmModel(sections, max_rotation, goal_speed, box_size, hold_steps), render_mode)
        self.sections = self.model.sections

    def _initial_state(self, options: dict | None) -> list[float]:
        q = self.np_random.uniform(-math.pi, math.pi, self.sections).tolist()
        goal = self.np_random.uniform(-GOAL_RANGE, GOAL_RANGE, 2).tolist()
        return [*q, *goal, 0.0]

    def _info(self, extra: Any) -> dict[str, Any]:
        in_box, success = extra
        return {"in_box": bool(in_box), "is_success": bool(success)}

    def _draw(self, surf, pygame, gfxdraw) -> None:
        size = self.screen_size[0]
        scale = size / 2.2  # world [-1.1, 1.1]^2

        def to_px(x, y):
            return (round((x + 1.1) * scale), round((y + 1.1) * scale))

        n = self.sections
        assert self._state is not None  # render draws only after reset
        q, (gx, gy) = self._state[:n], self._state[n : n + 2]
        # the workspace, the arm's reach and the goal box's region
        pygame.draw.rect(surf, (60, 60, 60), pygame.Rect(*to_px(-1.0, -1.0), round(2 * scale), round(2 * scale)), 2)
        gfxdraw.aacircle(surf, *to_px(0.0, 0.0), round(REACH * scale), (210, 210, 210))
        left, bottom = to_px(-GOAL_RANGE, -GOAL_RANGE)
        span = round(2 * GOAL_RANGE * scale)
        pygame.draw.rect(surf, (225, 225, 225), pygame.Rect(left, bottom, span, span), 1)
        # the goal box
        half = 0.5 * self.model.box_size
        bx, by = to_px(gx - half, gy - half)
        side = max(2, round(self.model.box_size * scale))
        pygame.draw.rect(surf, (235, 200, 40), pygame.Rect(bx, by, side, side))
        # the arm: sections, joints (green), finger (red)
        points = [(0.0, 0.0), *self.model.joints(q, SCALAR)]
        width = max(3, int(0.06 * scale / max(1.0, n / 3)))
        for start, end in itertools.pairwise(points):
            pygame.draw.line(surf, (60, 110, 200), to_px(*start), to_px(*end), width)
        radius = max(4, round(0.8 * width))
        for x, y in points[:-1]:
            gfxdraw.aacircle(surf, *to_px(x, y), radius, (40, 160, 60))
            gfxdraw.filled_circle(surf, *to_px(x, y), radius, (40, 160, 60))
        gfxdraw.aacircle(surf, *to_px(*points[-1]), radius, (200, 40, 40))
        gfxdraw.filled_circle(surf, *to_px(*points[-1]), radius, (200, 40, 40))
        gfxdraw.filled_circle(surf, *to_px(0.0, 0.0), radius + 2, (30, 30, 30))
