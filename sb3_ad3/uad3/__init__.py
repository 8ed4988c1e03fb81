from sb3_ad3.uad3.policies import CnnPolicy, MlpPolicy, MultiInputPolicy
from sb3_ad3.uad3.uad3 import UAD3

__all__ = ["UAD3", "CnnPolicy", "MlpPolicy", "MultiInputPolicy"]
