"""Policy files: one ``.npz`` archive per controller, every byte that matters checksummed.

:func:`save_policy` writes the arrays (centres, design model, optionally a state) and a JSON
metadata record (kind, :data:`FILE_FORMAT`, settings, obs names, timing, fin limit, a SHA-256
checksum of every array and one of the metadata itself); :func:`load_policy` verifies all of it
before anything is used and rebuilds the policy (:meth:`MRACPolicy.save` and
:meth:`MRACPolicy.load` are these two).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from controllers.mrac.design import EnvDesign, env_design
from controllers.mrac.settings import MRACSettings
from controllers.mrac.state import MRACState, _readonly

if TYPE_CHECKING:
    from controllers.mrac.policy import MRACPolicy

__all__ = ["FILE_FORMAT", "PolicyFileError", "load_policy", "save_policy"]

Array = NDArray[np.float64]

FILE_FORMAT = "controllers.mrac/2"


class PolicyFileError(ValueError):
    """A saved policy file is corrupt, of another kind, or does not match what is expected."""


def save_policy(policy: MRACPolicy, path: str | Path, state: MRACState | None = None) -> Path:
    """Write settings, design, centres and (optionally) a state to one ``.npz`` file.

    The file holds the arrays and a JSON metadata record (kind, format, settings, obs
    names, timing, fin limit, a SHA-256 checksum of every array and one of the metadata
    itself, so that every byte that matters is checksummed).

    :param policy: the policy.
    :param path: target path (``.npz`` is appended by numpy if missing).
    :param state: state to store (``RKHSMRAC.load(path).saved_state``), or None.
    """
    arrays: dict[str, np.ndarray] = {
        "centres": np.asarray(policy.centers),
        "design_a": policy.design.design_a,
        "design_b": policy.design.design_b,
    }
    if state is not None:
        if state.coefficients_t.shape[2] != policy.n_centers:
            raise ValueError(
                f"state has N={state.coefficients_t.shape[2]}, policy N={policy.n_centers}"
            )
        arrays.update({f"state.{n}": np.asarray(getattr(state, n)) for n in MRACState.ARRAY_FIELDS})
    meta = {
        "format": FILE_FORMAT,
        "kind": policy.kind,
        "settings": policy.settings.to_dict(),
        "obs_names": list(policy.design.obs_names),
        "control_dt": policy.design.control_dt,
        "fin_limit_rad": policy.design.fin_limit_rad,
        "has_state": state is not None,
        "checksums": {k: _checksum(v) for k, v in arrays.items()},
    }
    meta["metadata_checksum"] = _metadata_checksum(meta)
    path = Path(path)
    np.savez(path, metadata=np.array(json.dumps(meta)), **arrays)
    return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")


def load_policy(cls: type[MRACPolicy], path: str | Path, env: Any = None) -> MRACPolicy:
    """Load a policy of class ``cls`` written by :func:`save_policy`; the stored state is
    ``policy.saved_state``.

    :param cls: the policy class (its ``kind`` must be the file's).
    :param path: file path.
    :param env: optional env; if given, its obs names, timing, fin limit and design model
        must match the file's (the error names what differs).
    :raises PolicyFileError: corrupt file, another policy kind, or a mismatch with ``env``.
    """
    meta, arrays = _read_policy_file(Path(path))
    if meta["kind"] != cls.kind:
        raise PolicyFileError(f"{path} holds a {meta['kind']!r} policy, not {cls.kind!r}")
    for name in ("design_a", "design_b", "centres"):
        if name not in arrays:
            raise PolicyFileError(f"{path}: array {name!r} is missing")
    try:
        design = EnvDesign(
            tuple(meta["obs_names"]),
            float(meta["control_dt"]),
            float(meta["fin_limit_rad"]),
            _finite_float_array(arrays["design_a"], "design_a"),
            _finite_float_array(arrays["design_b"], "design_b"),
        )
        settings = MRACSettings.from_dict(meta["settings"])
        cls.check_kind_settings(settings)
    except (TypeError, ValueError) as exc:
        raise PolicyFileError(f"{path}: invalid design or settings: {exc}") from None
    if env is not None:
        _compare_design(design, env_design(env), path)
    try:
        centres = _finite_float_array(arrays["centres"], "centres") if settings.use_kernel else None
        policy = cls(settings, design, centres)
    except (TypeError, ValueError, np.linalg.LinAlgError) as exc:
        raise PolicyFileError(f"{path}: the stored policy cannot be built: {exc}") from None
    if meta["has_state"]:
        policy.saved_state = _stored_state(arrays, policy.n_centers, path)
    return policy


def _checksum(array: np.ndarray) -> str:
    arr = np.ascontiguousarray(array)
    return hashlib.sha256(
        str(arr.dtype).encode() + str(arr.shape).encode() + arr.tobytes()
    ).hexdigest()


def _metadata_checksum(meta: Mapping[str, Any]) -> str:
    """SHA-256 of the metadata record without its own checksum (canonical JSON)."""
    body = {k: v for k, v in meta.items() if k != "metadata_checksum"}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


#: metadata key -> (accepted types, description), checked before anything is used
_META_FIELDS: dict[str, tuple[tuple[type, ...], str]] = {
    "format": ((str,), "a string"),
    "kind": ((str,), "a string"),
    "settings": ((dict,), "a mapping"),
    "obs_names": ((list,), "a list of names"),
    "control_dt": ((int, float), "a number"),
    "fin_limit_rad": ((int, float), "a number"),
    "has_state": ((bool,), "a bool"),
    "checksums": ((dict,), "a mapping"),
    "metadata_checksum": ((str,), "a string"),
}


def _read_policy_file(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Metadata and arrays of a policy file, all checksums verified.

    :raises PolicyFileError: for anything that is not an intact file written by
        :meth:`MRACPolicy.save` (unreadable, truncated, not an ``.npz`` archive, malformed or
        edited metadata, an array that does not match its checksum).
    """
    try:
        data = np.load(path, allow_pickle=False)
    except Exception as exc:  # any failure to open or parse is a bad file (zip, npy, OS errors)
        raise PolicyFileError(f"{path} is not a readable policy file: {exc!r}") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise PolicyFileError(
            f"{path} is not a readable policy file: it holds a single array, not the .npz "
            f"archive MRACPolicy.save writes"
        )
    try:
        with data:
            arrays = {k: data[k] for k in data.files}
    except Exception as exc:  # truncated or bit-flipped members: zlib, zip, format errors
        raise PolicyFileError(f"{path} is not a readable policy file: {exc!r}") from None
    meta = _read_metadata(arrays.pop("metadata", None), path)
    if set(meta["checksums"]) != set(arrays):
        raise PolicyFileError(
            f"{path}: arrays {sorted(arrays)} differ from the recorded {sorted(meta['checksums'])}"
        )
    for name, digest in meta["checksums"].items():
        if _checksum(arrays[name]) != digest:
            raise PolicyFileError(
                f"{path}: array {name!r} does not match its checksum (corrupt file)"
            )
    return meta, arrays


def _read_metadata(record: np.ndarray | None, path: Path) -> dict[str, Any]:
    if record is None:
        raise PolicyFileError(f"{path} has no 'metadata' record; not written by MRACPolicy.save")
    if record.shape != () or record.dtype.kind != "U":
        raise PolicyFileError(f"{path}: the metadata record is not a JSON string")
    try:
        meta = json.loads(str(record))
    except json.JSONDecodeError as exc:
        raise PolicyFileError(f"{path}: metadata is not valid JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise PolicyFileError(
            f"{path}: metadata must be a JSON object, got a {type(meta).__name__}"
        )
    if meta.get("format") != FILE_FORMAT:
        raise PolicyFileError(f"{path}: format {meta.get('format')!r}, expected {FILE_FORMAT!r}")
    for key, (types, what) in _META_FIELDS.items():
        value = meta.get(key)
        if not isinstance(value, types) or (types == (int, float) and isinstance(value, bool)):
            raise PolicyFileError(f"{path}: metadata {key!r} must be {what}, got {value!r}")
    if meta["metadata_checksum"] != _metadata_checksum(meta):
        raise PolicyFileError(
            f"{path}: the metadata (settings, kind, design) does not match its checksum "
            f"(edited or corrupt file)"
        )
    return meta


def _finite_float_array(array: np.ndarray, name: str) -> Array:
    if array.dtype.kind != "f" or not np.all(np.isfinite(array)):
        raise ValueError(f"array {name!r} must be finite floats")
    return np.asarray(array, dtype=np.float64)


def _stored_state(arrays: dict[str, np.ndarray], n_centers: int, path: Any) -> MRACState:
    """The MRACState of a file, checked: present, of the right dtypes and shapes, finite."""
    parts = {}
    for name in MRACState.ARRAY_FIELDS:
        key = f"state.{name}"
        if key not in arrays:
            raise PolicyFileError(f"{path}: the stored state lacks {key!r}")
        arr = arrays[key]
        kind = "i" if name == "counters" else "f"
        if arr.dtype.kind != kind:
            raise PolicyFileError(f"{path}: stored {key} has dtype {arr.dtype}")
        if kind == "f" and not np.all(np.isfinite(arr)):
            raise PolicyFileError(f"{path}: stored {key} has non-finite entries")
        parts[name] = _readonly(np.array(arr, dtype=np.int64 if kind == "i" else np.float64))
    state = MRACState(**parts)
    try:
        state.validate(n_centers)
    except ValueError as exc:
        raise PolicyFileError(f"{path}: {exc}") from None
    return state


def _compare_design(stored: EnvDesign, actual: EnvDesign, path: Any) -> None:
    diffs = []
    if stored.obs_names != actual.obs_names:
        diffs.append(f"obs_names {stored.obs_names} != {actual.obs_names}")
    for name in ("control_dt", "fin_limit_rad"):
        if not math.isclose(getattr(stored, name), getattr(actual, name), rel_tol=1e-12):
            diffs.append(f"{name} {getattr(stored, name)} != {getattr(actual, name)}")
    for name in ("design_a", "design_b"):
        if not np.allclose(getattr(stored, name), getattr(actual, name), rtol=1e-12, atol=0.0):
            diffs.append(
                f"{name} differs (max |diff| "
                f"{np.max(np.abs(getattr(stored, name) - getattr(actual, name))):.3e})"
            )
    if diffs:
        raise PolicyFileError(f"{path} does not match the env: " + "; ".join(diffs))
