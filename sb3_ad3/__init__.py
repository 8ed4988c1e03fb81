import os

try:
    from sb3_ad3 import envs  # noqa: F401  (registers the paper's environments with gymnasium)
except ImportError as error:  # pragma: no cover - only where sb3_ad3/envs (a link to ../envs) is missing
    _here = os.path.dirname(os.path.abspath(__file__))
    if not os.path.isdir(os.path.join(_here, "envs")) and os.path.isdir(os.path.join(_here, os.pardir, "envs")):
        raise ImportError(
            f"sb3_ad3 is being imported from its source tree ({_here}), whose sb3_ad3/envs link to the top-level "
            "envs/ folder is missing (a checkout without symbolic links, e.g. git on Windows with "
            "core.symlinks=false). Install the clone with `pip install -e .` (its install maps envs/ into the "
            "package), or run Python from another directory to use the installed sb3_ad3."
        ) from error
    raise
from sb3_ad3.ad3 import AD3
from sb3_ad3.ad3.ad3 import td3_parameters
from sb3_ad3.common.callbacks import OverestimationCallback, ParallelEvalCallback
from sb3_ad3.common.noise import DecayingNormalActionNoise, NoiseDecayCallback
from sb3_ad3.common.yaml_entry import paper_hyperparams
from sb3_ad3.uad3 import UAD3
from sb3_ad3.uddpg import UDDPG
from sb3_ad3.utd3 import UTD3

with open(os.path.join(os.path.dirname(__file__), "version.txt")) as file_handler:
    __version__ = file_handler.read().strip()

__all__ = [
    "AD3",
    "UAD3",
    "UDDPG",
    "UTD3",
    "DecayingNormalActionNoise",
    "NoiseDecayCallback",
    "OverestimationCallback",
    "ParallelEvalCallback",
    "__version__",
    "paper_hyperparams",
    "td3_parameters",
]
