"""The paper's environments (installed as ``sb3_ad3.envs``)."""
