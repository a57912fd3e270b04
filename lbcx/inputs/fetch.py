"""Fetch the paper's published files (pooch), check hashes, unpickle safely.

Files come from the upstream repository at a pinned commit.  A file is
looked for, in order, in the folder ``LBCX_DATA_DIR`` names (hash-checked and
copied into the cache, so later commands need the variable no more), in the
cache (the project's ``data/``, or ``LBCX_CACHE_DIR``), and else downloaded
by pooch into the cache from ``LBCX_DATA_URL`` (a mirror of the upstream
folder) or the upstream repository.
"""

from __future__ import annotations

import os
import pickle
import shutil
from pathlib import Path

import numpy as np
import pooch
import yaml

UPSTREAM_COMMIT = "93e5aad72c91d75f445e303264651b49caec058a"
BASE_URL = f"https://raw.githubusercontent.com/NREL/learning-building-control/{UPSTREAM_COMMIT}/lbc/data/"

#: sha256 of each upstream file (SOURCE.md of the mirror).
REGISTRY: dict[str, str] = {
    "models.p": "e59126a47175164c23930a2b6a404f493688bf68736a36602dab46890b8646d4",
    "real_time_price.csv": "0bfa484fc373aad7694242db845632df43df013fa153bc9ed53880ee0cde66ec",
    "comfort-band.csv": "af52faaa89d453e7069e1477fc3e6625ee0bd194bca0383bcb6dc549573ce420",
}

PROJECT_ROOT = Path(__file__).resolve().parents[2]

#: How to make the published files reachable, for the error when none of the ways works.
HOW_TO_GET = ("set LBCX_DATA_DIR to a folder holding " + ", ".join(REGISTRY)
              + " (the paper's published files), or LBCX_DATA_URL to a mirror of them, or connect to the network")


class DataError(ValueError):
    """Bad or missing input data; the message names the file (and column)."""


def cache_dir() -> Path:
    """Where downloads and generated inputs go: ``LBCX_CACHE_DIR`` or ``<project>/data``."""
    env = os.environ.get("LBCX_CACHE_DIR")
    path = Path(env) if env else PROJECT_ROOT / "data"
    path.mkdir(parents=True, exist_ok=True)
    return path


def file_sha256(path: str | os.PathLike) -> str:
    """sha256 of a file's bytes (hex): the pinned upstream files' check, and what a run read (tracking)."""
    return pooch.file_hash(str(path), alg="sha256")


def _check_hash(path: Path, name: str) -> None:
    got = file_sha256(path)
    if got != REGISTRY[name]:
        raise DataError(
            f"{path}: sha256 {got} does not match the pinned upstream hash {REGISTRY[name]} "
            f"of {name}; the file is corrupt or not the published one"
        )


def fetch(name: str, data_dir: str | os.PathLike | None = None) -> Path:
    """Return a local, hash-checked path to upstream file ``name``.

    ``data_dir`` (default ``$LBCX_DATA_DIR``) is looked in first, and a file found there is
    copied into :func:`cache_dir`; then the cache; else the file is downloaded into it.
    """
    if name not in REGISTRY:
        raise DataError(f"{name}: not an upstream data file (known: {', '.join(REGISTRY)})")
    data_dir = data_dir if data_dir is not None else os.environ.get("LBCX_DATA_DIR")
    cached = cache_dir() / name
    if data_dir:
        folder = Path(data_dir)
        if not folder.is_dir():
            raise DataError(f"LBCX_DATA_DIR={folder}: not a directory")
        local = folder / name
        if local.is_file():
            _check_hash(local, name)
            if not cached.is_file():
                _copy_into_cache(local, cached)
            return local
    if cached.is_file():
        _check_hash(cached, name)
        return cached
    url = os.environ.get("LBCX_DATA_URL", BASE_URL).rstrip("/") + "/" + name
    try:
        path = pooch.retrieve(url, known_hash=f"sha256:{REGISTRY[name]}", fname=name, path=cache_dir(),
                              progressbar=False)
    except ValueError as err:  # pooch's hash mismatch
        raise DataError(f"{name}: downloaded file failed its sha256 check ({err})") from err
    except Exception as err:  # network errors come in many types
        raise DataError(f"{name}: not in LBCX_DATA_DIR ({data_dir or 'unset'}) nor in {cache_dir()}, and "
                        f"downloading {url} failed ({type(err).__name__}); {HOW_TO_GET}") from err
    return Path(path)


def _copy_into_cache(src: Path, dst: Path) -> None:
    """Copy a checked file into the cache through a temporary name: a parallel reader never sees half a file."""
    tmp = dst.with_name(f".{dst.name}.{os.getpid()}.tmp")
    try:
        shutil.copyfile(src, tmp)
        os.replace(tmp, dst)
    except OSError:  # a read-only cache: the file is still used from data_dir
        tmp.unlink(missing_ok=True)


def fetch_all(data_dir: str | os.PathLike | None = None) -> list[Path]:
    """Every published file, fetched and checked (the test suite's first step)."""
    return [fetch(name, data_dir) for name in REGISTRY]


_NUMPY_GLOBALS = {
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"),
}


class _NumpyOnlyUnpickler(pickle.Unpickler):
    """Admit only numpy's array reconstruction globals; refuse anything else."""

    def __init__(self, file, path: Path) -> None:
        super().__init__(file)
        self._path = path

    def find_class(self, module: str, name: str):
        if (module, name) in _NUMPY_GLOBALS:
            # numpy 2 renamed numpy.core to numpy._core; either spelling loads.
            if module.startswith("numpy.core"):
                module = module.replace("numpy.core", "numpy._core", 1)
            return super().find_class(module, name)
        raise DataError(
            f"{self._path}: the pickle asks for {module}.{name}; only numpy array globals are "
            "allowed, refusing to load it"
        )


def safe_unpickle(path: str | os.PathLike) -> object:
    """Load a pickle that may hold only numpy arrays, scalars and builtins."""
    path = Path(path)
    with open(path, "rb") as f:
        try:
            return _NumpyOnlyUnpickler(f, path).load()
        except DataError:
            raise
        except Exception as err:
            raise DataError(f"{path}: not a readable pickle ({type(err).__name__}: {err})") from err


_MODEL_SHAPES = {
    "A": (5,), "B": (4, 5), "C": (5,), "mean_output": (5,), "u_neighbor": (5,),
    "hvac_parameters": (3,), "delta_t": (),
}


def load_model(path: str | os.PathLike) -> dict:
    """Load and validate the ROM dict of ``models.p``, or of a YAML/JSON model file with the same keys
    (:mod:`lbcx.identify.model_file`, what identification writes)."""
    path = Path(path)
    if path.suffix.lower() in (".yaml", ".yml", ".json"):
        if not path.is_file():
            raise DataError(f"building.model={path}: file not found")
        model = yaml.safe_load(path.read_text())  # JSON is YAML
        if not isinstance(model, dict):
            raise DataError(f"{path}: expected a mapping of model keys, got {type(model).__name__}")
    else:
        model = safe_unpickle(path)
    if not isinstance(model, dict):
        raise DataError(f"{path}: expected a dict of arrays, got {type(model).__name__}")
    for key, shape in _MODEL_SHAPES.items():
        if key not in model:
            raise DataError(f"{path}: key {key!r} missing")
        arr = np.asarray(model[key])
        if arr.shape != shape:
            raise DataError(f"{path}: key {key!r} has shape {arr.shape}, expected {shape}")
        if not np.all(np.isfinite(arr.astype(float))):
            raise DataError(f"{path}: key {key!r} holds non-finite values")
    nbr = np.asarray(model["u_neighbor"])
    if nbr.min() < 0 or nbr.max() > 4:
        raise DataError(f"{path}: key 'u_neighbor' must hold zone indices 0..4, got {nbr.tolist()}")
    return model
