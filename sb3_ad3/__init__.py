import os

from sb3_ad3 import envs  # noqa: F401  (registers the paper's environments with gymnasium)

with open(os.path.join(os.path.dirname(__file__), "version.txt")) as file_handler:
    __version__ = file_handler.read().strip()

__all__ = ["__version__"]
