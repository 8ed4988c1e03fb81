from sb3_ad3.ad3.ad3 import AD3
from sb3_ad3.ad3.policies import AD3Policy, CnnPolicy, MlpPolicy, MultiInputPolicy, WeightNetwork

__all__ = ["AD3", "AD3Policy", "CnnPolicy", "MlpPolicy", "MultiInputPolicy", "WeightNetwork"]
