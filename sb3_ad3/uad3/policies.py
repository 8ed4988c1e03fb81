"""UAD3 uses AD3's networks unchanged."""

from sb3_ad3.ad3.policies import AD3Policy, CnnPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["AD3Policy", "CnnPolicy", "MlpPolicy", "MultiInputPolicy"]
