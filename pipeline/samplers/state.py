"""Plain-array checkpoints: RNG state, config and small values as numpy arrays (no pickle).

A sampler's ``state_arrays()`` is a ``dict[str, np.ndarray]`` that ``np.savez`` writes and
``np.load(..., allow_pickle=False)`` reads back: only numeric, bool and fixed-width unicode
arrays, never object arrays. Strings (the sampler name, the config as JSON, sample kinds) are
stored as unicode arrays; a missing float is NaN; a missing vector is an array of shape (0,).
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from pipeline.errors import ConfigError

FORMAT_VERSION = 1
_MASK64 = (1 << 64) - 1


def make_rng(seed: int | np.random.SeedSequence) -> np.random.Generator:
    """A PCG64 generator from an int or a ``SeedSequence`` (never numpy's global RNG)."""
    if isinstance(seed, np.random.SeedSequence):
        seq = seed
    elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        if seed < 0:
            raise ConfigError(f"must be >= 0, got {seed}", field="seed")
        seq = np.random.SeedSequence(int(seed))
    else:
        raise ConfigError(f"must be an int or numpy.random.SeedSequence, got {seed!r}",
                          field="seed")
    return np.random.Generator(np.random.PCG64(seq))


def rng_to_array(rng: np.random.Generator) -> np.ndarray:
    """(6,) uint64: PCG64's 128-bit state and increment as hi/lo words, then the uint32 cache."""
    st = rng.bit_generator.state
    if st["bit_generator"] != "PCG64":
        raise TypeError(f"only PCG64 generators can be saved, got {st['bit_generator']}")
    s, inc = st["state"]["state"], st["state"]["inc"]
    words = [s >> 64, s & _MASK64, inc >> 64, inc & _MASK64, st["has_uint32"], st["uinteger"]]
    return np.array(words, dtype=np.uint64)


def rng_from_array(words: np.ndarray) -> np.random.Generator:
    """The generator saved by ``rng_to_array``, in exactly the same state."""
    w = [int(v) for v in np.asarray(words, dtype=np.uint64)]
    bitgen = np.random.PCG64()
    bitgen.state = {
        "bit_generator": "PCG64",
        "state": {"state": (w[0] << 64) | w[1], "inc": (w[2] << 64) | w[3]},
        "has_uint32": w[4],
        "uinteger": w[5],
    }
    return np.random.Generator(bitgen)


def str_array(text: str) -> np.ndarray:
    """A 0-d unicode array holding one string."""
    return np.array(text, dtype=np.str_)


def kinds_array(kinds: list[str]) -> np.ndarray:
    """(n,) unicode array of sample kinds (dtype '<U8' even when empty)."""
    return np.array(kinds, dtype="<U8")


def vector_or_empty(x: np.ndarray | None) -> np.ndarray:
    """A float64 copy of x, or shape (0,) for None."""
    return np.zeros(0) if x is None else np.array(x, dtype=np.float64)


def vector_or_none(a: np.ndarray) -> np.ndarray | None:
    a = np.asarray(a, dtype=np.float64)
    return None if a.size == 0 else a.copy()


def get_str(arrays: Mapping[str, np.ndarray], key: str) -> str:
    return str(require(arrays, key)[()])


def get_int(arrays: Mapping[str, np.ndarray], key: str) -> int:
    return int(require(arrays, key)[()])


def get_float(arrays: Mapping[str, np.ndarray], key: str) -> float:
    return float(require(arrays, key)[()])


def require(arrays: Mapping[str, np.ndarray], key: str) -> np.ndarray:
    """The array under ``key``; a clear error when a checkpoint lacks it."""
    try:
        return np.asarray(arrays[key])
    except KeyError:
        raise ConfigError(f"sampler checkpoint lacks {key!r}", field=key) from None


def check_format(arrays: Mapping[str, np.ndarray]) -> None:
    version = get_int(arrays, "format_version")
    if version != FORMAT_VERSION:
        raise ConfigError(
            f"unsupported sampler checkpoint format {version} (this build reads {FORMAT_VERSION})",
            field="format_version",
        )
