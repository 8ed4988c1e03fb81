"""UDDPG uses DDPG's networks (SB3's TD3Policy with one critic) unchanged."""

from stable_baselines3.td3.policies import CnnPolicy, MlpPolicy, MultiInputPolicy, TD3Policy

__all__ = ["CnnPolicy", "MlpPolicy", "MultiInputPolicy", "TD3Policy"]
