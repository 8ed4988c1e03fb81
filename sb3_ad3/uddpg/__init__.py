from sb3_ad3.uddpg.policies import CnnPolicy, MlpPolicy, MultiInputPolicy
from sb3_ad3.uddpg.uddpg import UDDPG

__all__ = ["UDDPG", "CnnPolicy", "MlpPolicy", "MultiInputPolicy"]
