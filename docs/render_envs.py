"""Regenerate the environment pictures in docs/ from the environments' own rgb_array rendering.

python docs/render_envs.py
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pygame

from sb3_ad3.envs.batched import SCALAR  # importing sb3_ad3.envs registers the environments

DOCS = Path(__file__).resolve().parent

# picture -> (env id, seed of reset, joint angles of the arm or None)
PICTURES = {
    "maze1.png": ("AD3/Maze1-v1", 0, None),
    "maze2.png": ("AD3/Maze2-v1", 0, None),
    "maze3.png": ("AD3/Maze3-v1", 0, None),
    "robot_arm2.png": ("AD3/RobotArm2-v0", 0, [0.3, 1.4]),
    "robot_arm7.png": ("AD3/RobotArm7-v0", 0, [0.2, 0.35, 0.35, 0.35, 0.35, 0.35, 0.35]),
}


def save_frame(frame, path: Path) -> None:
    pygame.image.save(pygame.surfarray.make_surface(frame.transpose(1, 0, 2)), str(path))


def main() -> None:
    for name, (env_id, seed, angles) in PICTURES.items():
        env = gym.make(env_id, render_mode="rgb_array")
        env.reset(seed=seed)
        if angles is not None:  # pose the arm, with the goal box a little beyond its finger
            finger = np.array(env.unwrapped.model.joints(angles, SCALAR)[-1])
            env.unwrapped.state = [*angles, *np.clip(1.2 * finger, -0.7, 0.7), 0.0]
        if env_id.startswith("AD3/Maze"):  # the agent at the start cell's centre, clear of the walls
            env.unwrapped.state = list(env.unwrapped.model.start_centre)
        save_frame(env.render(), DOCS / name)
        env.close()
        print(f"{env_id} -> docs/{name}")


if __name__ == "__main__":
    main()
