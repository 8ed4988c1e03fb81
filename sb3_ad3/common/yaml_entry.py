"""One task's entry of a hyperparameter file (``hyperparams/<algo>.yml``, Table 1) into a model.

The same builder serves ``sb3-ad3-zoo`` (:mod:`sb3_ad3.zoo`), the benchmark runner and users
(:func:`paper_hyperparams`). An entry holds:

- constructor keyword arguments (``learning_rate``, ``buffer_size``, ``policy``, ...), passed as they are;
- ``policy_kwargs``: a mapping, or RL-Zoo's string form ``"dict(net_arch=[400, 300])"``, read without
  ``eval`` (:func:`parse_kwargs`);
- the exploration noise of the shipped files: a ``callback:`` entry ``sb3_ad3.NoiseDecayCallback`` with the noise as
  its keyword arguments (``std``, ``std_units``, ``decay``, ``min_std``), a form stock RL-Zoo passes through
  (:func:`noise_keys` turns it into the noise keys below);
- the noise keys (:data:`NOISE_KEYS`): ``noise_type`` (``decaying-normal``, ours, or RL-Zoo's ``normal`` and
  ``ornstein-uhlenbeck``), ``noise_std``, ``noise_std_units`` (``scaled``: a fraction of the half-range, as
  RL-Zoo; ``action``: the env's units, Table 1's), ``noise_decay`` and ``noise_min_std`` (decaying-normal
  only), built into ``action_noise`` (:func:`build_action_noise`);
- ``callback``: a class path, a list of them, or of ``{class path: kwargs}``, built into callbacks for
  ``learn`` (:func:`build_callbacks`);
- keys of the run, not of the model (:data:`RUN_KEYS`: ``n_timesteps``, ``env_kwargs``, ...), left out.
"""

from __future__ import annotations

import ast
import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise, OrnsteinUhlenbeckActionNoise

import sb3_ad3.envs
import sb3_ad3.hyperparams
from sb3_ad3.common.noise import DecayingNormalActionNoise
from sb3_ad3.common.utils import load_class
from sb3_ad3.common.virtual_agents import VirtualAgentsMixin

#: folder of the shipped files (installed as the package ``sb3_ad3.hyperparams``)
HYPERPARAMS_DIR = Path(sb3_ad3.hyperparams.__file__).resolve().parent
NOISE_TYPES = ("decaying-normal", "normal", "ornstein-uhlenbeck")
NOISE_UNITS = ("scaled", "action")
NOISE_KEYS = ("noise_type", "noise_std", "noise_std_units", "noise_decay", "noise_min_std")
#: keys of an entry that describe the run (its length, its env), not the model
RUN_KEYS = (
    "n_timesteps",
    "env_kwargs",
    "n_envs",
    "normalize",
    "env_wrapper",
    "vec_env_wrapper",
    "frame_stack",
    "monitor_kwargs",
)


def learns_from_virtual_agents(algorithm: type | object) -> bool:
    """Is ``algorithm`` (a class or a model) one of the unbiased algorithms, trained on IID virtual agents
    (UAD3, UDDPG, UTD3: one iteration is ``n_samples`` timesteps and one update, no replay memory)?"""
    cls = algorithm if isinstance(algorithm, type) else type(algorithm)
    return issubclass(cls, VirtualAgentsMixin)


# --- the files --------------------------------------------------------------------------------------


def shipped_algos() -> list[str]:
    """The algorithms with a shipped file: ad3, ddpg, td3, uad3, uddpg, utd3."""
    return sorted(path.stem for path in HYPERPARAMS_DIR.glob("*.yml"))


def hyperparams_path(algo: str) -> str:
    """Path of the shipped file of ``algo``."""
    path = HYPERPARAMS_DIR / f"{algo}.yml"
    if not path.is_file():
        raise ValueError(f"sb3_ad3 ships no hyperparameter file for {algo!r}; it has {shipped_algos()}")
    return str(path)


def load_entry(algo: str, env_id: str) -> dict[str, Any]:
    """The entry of ``env_id`` in the shipped file of ``algo``, as a fresh dict."""
    import yaml

    path = hyperparams_path(algo)
    with open(path) as file:
        entries = yaml.safe_load(file)
    if env_id not in entries:
        raise ValueError(f"hyperparams/{algo}.yml has no entry for {env_id!r}; its tasks: {sorted(entries)}")
    return copy.deepcopy(entries[env_id])


# --- policy_kwargs as text ----------------------------------------------------------------------------

#: modules whose classes a kwargs text may name (activation functions, optimizers)
_CLASS_MODULES: dict[str, Any] = {
    "nn": th.nn,
    "th.nn": th.nn,
    "torch.nn": th.nn,
    "th.optim": th.optim,
    "torch.optim": th.optim,
    "optim": th.optim,
}
_ALLOWED = (
    "dict(...) with keyword arguments, {...}, [...], (...), numbers, strings, True, False, None, "
    "and classes of torch.nn / torch.optim (nn.ReLU, th.optim.Adam)"
)


def _dotted(node: ast.expr) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return None if head is None else f"{head}.{node.attr}"
    return None


def _literal(node: ast.expr, text: str, key: str) -> Any:
    def refuse(what: str) -> ValueError:
        return ValueError(f"{key}: cannot read {text!r}: {what} is not allowed (allowed: {_ALLOWED})")

    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, str, bool, type(None))):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        value = _literal(node.operand, text, key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise refuse("a sign before a non-number")
        return -value if isinstance(node.op, ast.USub) else value
    if isinstance(node, (ast.List, ast.Tuple)):
        items = [_literal(item, text, key) for item in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    if isinstance(node, ast.Dict):
        if any(k is None for k in node.keys):
            raise refuse("'**' unpacking")
        keys = cast(list[ast.expr], node.keys)  # no None ('**'): refused above
        return {_literal(k, text, key): _literal(v, text, key) for k, v in zip(keys, node.values, strict=True)}
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict":
        if node.args or any(keyword.arg is None for keyword in node.keywords):
            raise refuse("dict() with positional arguments or '**'")
        return {keyword.arg: _literal(keyword.value, text, key) for keyword in node.keywords}
    name = _dotted(node)
    if name is not None and "." in name:
        module, _, attr = name.rpartition(".")
        cls = getattr(_CLASS_MODULES.get(module), attr, None)
        if isinstance(cls, type) and issubclass(cls, (th.nn.Module, th.optim.Optimizer)):
            return cls
        raise refuse(f"the name {name!r}")
    if isinstance(node, ast.Call):
        raise refuse(f"a call of {_dotted(node.func) or 'an expression'}")
    raise refuse(f"the expression {ast.unparse(node)!r}")


def parse_kwargs(value: str | Mapping[str, Any] | None, key: str = "policy_kwargs") -> dict[str, Any]:
    """``policy_kwargs`` (or another kwargs entry, named ``key`` in errors) as a new dict: a mapping is
    copied; a string such as ``"dict(net_arch=[400, 300], activation_fn=nn.ReLU)"`` is parsed, never run.
    Anything beyond plain data and torch.nn / torch.optim classes raises ValueError naming the text."""
    if value is None:
        return {}
    if isinstance(value, Mapping):
        return copy.deepcopy(dict(value))
    if not isinstance(value, str):
        raise ValueError(f"{key} must be a mapping or a string such as 'dict(net_arch=[64, 64])', got {value!r}")
    try:
        tree = ast.parse(value.strip(), mode="eval")
    except SyntaxError as error:
        raise ValueError(f"{key}: cannot read {value!r}: {error.msg}") from None
    result = _literal(tree.body, value, key)
    if not isinstance(result, dict):
        raise ValueError(f"{key}: {value!r} is not a mapping (write dict(...) or {{...}})")
    return result


# --- exploration noise --------------------------------------------------------------------------------


def half_range(action_space: spaces.Space) -> np.ndarray:
    """Half the width of each action dimension (what ``noise_std_units: action`` divides by)."""
    if not isinstance(action_space, spaces.Box):
        raise ValueError(f"noise_std_units: action needs a Box action space, got {action_space}")
    width = action_space.high.astype(np.float64) - action_space.low.astype(np.float64)
    if not np.all(np.isfinite(width)):
        raise ValueError("noise_std_units: action needs a bounded action space")
    return width / 2.0


def decaying_noise(
    std: Any, action_space: spaces.Space, units: str = "scaled", decay: float | None = None, min_std: Any = None
) -> DecayingNormalActionNoise:
    """The :class:`DecayingNormalActionNoise` of ``noise_type: decaying-normal``: ``noise_std`` in ``units``
    ("action": the env's action units, Table 1's convention; "scaled": SB3's [-1, 1]), ``noise_decay``
    (Var_dr, default the class's) and ``noise_min_std``."""
    if units not in NOISE_UNITS:
        raise ValueError(f"noise_std_units must be one of {NOISE_UNITS}, got {units!r}")
    if not isinstance(action_space, spaces.Box):
        raise ValueError(f"Action noise needs a Box action space, got {action_space}")
    kwargs: dict[str, Any] = {} if decay is None else {"decay": float(decay)}
    if min_std is not None:
        kwargs["min_sigma"] = min_std
    if units == "action":
        return DecayingNormalActionNoise(sigma=std, action_space=action_space, **kwargs)
    return DecayingNormalActionNoise(sigma=np.broadcast_to(std, action_space.shape).astype(np.float64), **kwargs)


def build_action_noise(
    noise_type: str | None,
    noise_std: Any,
    action_space: spaces.Space,
    noise_std_units: str | None = None,
    noise_decay: float | None = None,
    noise_min_std: Any = None,
) -> ActionNoise | None:
    """The action noise of an entry's noise keys (None for ``noise_type`` None). ``noise_std_units``
    None means ``scaled``; ``noise_decay`` and ``noise_min_std`` are for ``decaying-normal`` only."""
    if noise_type is None:
        return None
    units = noise_std_units or "scaled"
    if units not in NOISE_UNITS:
        raise ValueError(f"noise_std_units must be one of {NOISE_UNITS}, got {units!r}")
    noise_type = noise_type.strip()
    if noise_type not in NOISE_TYPES:
        raise ValueError(f"noise_type must be one of {NOISE_TYPES}, got {noise_type!r}")
    if noise_std is None:
        raise ValueError(f"noise_type {noise_type} needs noise_std")
    if noise_type == "decaying-normal":
        return decaying_noise(noise_std, action_space, units, noise_decay, noise_min_std)
    if noise_decay is not None or noise_min_std is not None:
        raise ValueError(f"noise_decay and noise_min_std need noise_type: decaying-normal, got {noise_type!r}")
    if not isinstance(action_space, spaces.Box):
        raise ValueError(f"Action noise needs a Box action space, got {action_space}")
    std = np.asarray(noise_std, dtype=np.float64)
    if units == "action":
        std = std / half_range(action_space)
    n_actions = action_space.shape[0]
    sigma = std * np.ones(n_actions)
    if noise_type == "normal":
        return NormalActionNoise(mean=np.zeros(n_actions), sigma=sigma)
    return OrnsteinUhlenbeckActionNoise(mean=np.zeros(n_actions), sigma=sigma)


# --- callbacks ----------------------------------------------------------------------------------------


def _load_class(path: str) -> type:
    try:
        return load_class(path)
    except ValueError as error:
        raise ValueError(f"callback: {error}") from None


def build_callbacks(spec: Any) -> list[BaseCallback]:
    """The callbacks of an entry's ``callback``: a class path (``sb3_ad3.NoiseDecayCallback``), a
    ``{class path: kwargs}`` mapping, a callback object, or a list of these; None gives none."""
    if spec is None:
        return []
    callbacks = []
    for item in spec if isinstance(spec, list) else [spec]:
        if isinstance(item, BaseCallback):
            callbacks.append(item)
        elif isinstance(item, str):
            callbacks.append(_load_class(item)())
        elif isinstance(item, Mapping) and len(item) == 1:
            ((path, kwargs),) = item.items()
            callbacks.append(_load_class(path)(**(kwargs or {})))
        else:
            raise ValueError(f"callback: cannot read {item!r} (a class path, or a one-key mapping path: kwargs)")
    return callbacks


#: the class paths of :class:`sb3_ad3.NoiseDecayCallback` an entry's ``callback`` may name
NOISE_CALLBACKS = ("sb3_ad3.NoiseDecayCallback", "sb3_ad3.common.noise.NoiseDecayCallback")
#: the callback's keyword arguments -> the noise keys
_CALLBACK_NOISE_KEYS = {
    "std": "noise_std",
    "std_units": "noise_std_units",
    "decay": "noise_decay",
    "min_std": "noise_min_std",
}


def noise_keys(entry: Mapping[str, Any], self_decaying: bool = False) -> dict[str, Any]:
    """``entry`` (a new dict) with the noise of its ``sb3_ad3.NoiseDecayCallback`` entry (keyword arguments with
    ``std``) as the noise keys: ``noise_type: decaying-normal``, ``noise_std``, ``noise_std_units``,
    ``noise_decay``, ``noise_min_std``, the values as written. The callback stays, as the plain class path
    ``sb3_ad3.NoiseDecayCallback`` (it decays the noise), unless ``self_decaying`` (AD3, UAD3, UDDPG and UTD3
    decay it themselves). An entry without such a callback is returned as it is (a copy)."""
    result = copy.deepcopy(dict(entry))
    spec = result.get("callback")
    items = spec if isinstance(spec, list) else [] if spec is None else [spec]
    kept, noise = [], None
    for item in items:
        if isinstance(item, Mapping) and len(item) == 1 and next(iter(item)) in NOISE_CALLBACKS:
            kwargs = dict(next(iter(item.values())) or {})
            if "std" in kwargs:
                noise = kwargs
                if not self_decaying:
                    kept.append(NOISE_CALLBACKS[0])
                continue
        kept.append(item)
    if noise is None:
        return result
    unknown = sorted(set(noise) - set(_CALLBACK_NOISE_KEYS))
    if unknown:
        raise ValueError(f"callback: NoiseDecayCallback takes {sorted(_CALLBACK_NOISE_KEYS)}, not {unknown}")
    result.pop("callback")
    result["noise_type"] = "decaying-normal"
    result.update({_CALLBACK_NOISE_KEYS[key]: value for key, value in noise.items()})
    if kept:
        result["callback"] = kept[0] if len(kept) == 1 else kept
    return result


def decays_noise_itself(algorithm: type) -> bool:
    """Does ``algorithm`` decay a :class:`DecayingNormalActionNoise` itself (AD3, UAD3, UDDPG, UTD3)?"""
    from sb3_ad3.ad3 import AD3

    return issubclass(algorithm, AD3) or learns_from_virtual_agents(algorithm)


# --- the builder --------------------------------------------------------------------------------------


def model_kwargs(entry: Mapping[str, Any], action_space: spaces.Space) -> tuple[dict[str, Any], list[BaseCallback]]:
    """An entry as ``(constructor keyword arguments, callbacks for learn)``: the noise keys become
    ``action_noise`` (for ``action_space``), ``policy_kwargs`` a new dict, ``callback`` the callbacks; the
    run's keys (:data:`RUN_KEYS`) are left out. The entry is not changed."""
    entry = noise_keys(entry)
    kwargs = {key: value for key, value in entry.items() if key not in RUN_KEYS and key not in NOISE_KEYS}
    callbacks = build_callbacks(kwargs.pop("callback", None))
    if "policy_kwargs" in kwargs:
        kwargs["policy_kwargs"] = parse_kwargs(kwargs["policy_kwargs"])
    noise = build_action_noise(action_space=action_space, **{key: entry.get(key) for key in NOISE_KEYS})
    if noise is not None:
        kwargs["action_noise"] = noise
    return kwargs, callbacks


def build_model(algorithm: type, entry: Mapping[str, Any], env: Any, **kwargs: Any) -> tuple[Any, list[BaseCallback]]:
    """``algorithm`` (a class) built from ``entry`` on ``env`` (``kwargs`` override the entry: seed, device,
    ...), and the callbacks the entry names, to pass to ``learn``."""
    hyperparams, callbacks = model_kwargs(noise_keys(entry, decays_noise_itself(algorithm)), env.action_space)
    policy = hyperparams.pop("policy", "MlpPolicy")
    return algorithm(policy, env, **{**hyperparams, **kwargs}), callbacks


def paper_hyperparams(algo: str, env_id: str, env: Any = None) -> dict[str, Any]:
    """The shipped entry of ``algo`` (ad3, uad3, uddpg, utd3, td3, ddpg) on ``env_id`` (a paper's task) as
    constructor keyword arguments, Table 1's values::

        env = sb3_ad3.envs.make_train_env("Pendulum-v1")  # Table 1's Max_EPS
        model = AD3("MlpPolicy", env, **paper_hyperparams("ad3", "Pendulum-v1", env))

    The action noise is built for ``env``'s action space (``env`` None: one made with ``gym.make(env_id)``,
    only read for that). Left out, as they are not the constructor's: ``n_timesteps`` (the run's length:
    pass it to ``learn``), ``policy`` (given to the constructor first), ``env_kwargs`` (the training
    episodes' limit, Max_EPS: make the env with ``make_train_env``) and the other keys of the run
    (:data:`RUN_KEYS`), and ``callback``: the td3 and ddpg entries name ``sb3_ad3.NoiseDecayCallback``,
    which their ``learn`` needs to decay the noise (``learn(..., callback=NoiseDecayCallback())``).
    Raises ValueError for an algorithm without a file or a task without an entry.
    """
    entry = load_entry(algo, env_id)
    if env is None:
        made = gym.make(env_id)
        action_space = made.action_space
        made.close()
    else:
        action_space = env.action_space
    kwargs, _ = model_kwargs(entry, action_space)
    kwargs.pop("policy", None)
    return kwargs
