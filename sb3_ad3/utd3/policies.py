"""UTD3 uses TD3's networks (SB3's TD3Policy: one actor, two critics) unchanged."""

from stable_baselines3.td3.policies import CnnPolicy, MlpPolicy, MultiInputPolicy, TD3Policy

__all__ = ["CnnPolicy", "MlpPolicy", "MultiInputPolicy", "TD3Policy"]
