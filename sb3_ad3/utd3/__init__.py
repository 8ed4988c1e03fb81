from sb3_ad3.utd3.policies import CnnPolicy, MlpPolicy, MultiInputPolicy
from sb3_ad3.utd3.utd3 import UTD3

__all__ = ["UTD3", "CnnPolicy", "MlpPolicy", "MultiInputPolicy"]
