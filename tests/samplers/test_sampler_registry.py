"""Names, seeds and config validation: one clear ConfigError each."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.errors import ConfigError
from pipeline.samplers import SAMPLER_NAMES, SamplerConfig, make_sampler


def test_sampler_names():
    assert SAMPLER_NAMES == ("sequential", "independent", "restart-best", "cma", "cma-warm",
                             "random")
    for name in SAMPLER_NAMES:
        assert make_sampler(name, 3, seed=0).name == name


def test_unknown_sampler_lists_the_valid_names_and_suggests():
    with pytest.raises(ConfigError) as err:
        make_sampler("sequentail", 3, seed=0)
    msg = str(err.value)
    assert "did you mean 'sequential'" in msg
    assert all(name in msg for name in SAMPLER_NAMES)
    assert isinstance(err.value, ValueError) and err.value.field == "sampler"


def test_seed_can_be_a_seed_sequence_and_nothing_else():
    seq = np.random.SeedSequence([7, 3])
    a = make_sampler("random", 3, seed=seq)
    b = make_sampler("random", 3, seed=np.random.SeedSequence([7, 3]))
    for s in (a, b):
        s.begin_run(np.zeros(3))
    assert np.array_equal(a.ask(5)[0], b.ask(5)[0])
    for bad in (1.5, "7", None, -1, True):
        with pytest.raises(ConfigError, match="seed"):
            make_sampler("random", 3, seed=bad)


def test_dim_and_config_types_are_checked():
    with pytest.raises(ConfigError, match="dim"):
        make_sampler("cma", 0, seed=0)
    with pytest.raises(ConfigError, match="config"):
        make_sampler("cma", 3, seed=0, config={"n_random": 3})


@pytest.mark.parametrize(
    "field,value",
    [
        ("n_random", -1), ("n_random", 2.5), ("p_greedy", 1.5), ("p_greedy", float("nan")),
        ("greedy_sigma", 0.0), ("rel_std", -0.1), ("sigma_min", 0.0), ("exponent", 2),
        ("exponent", True), ("n_keep", 0), ("batch_size", 0), ("cma_sigma0", float("inf")),
        ("cma_warm_sigma0", 0.0), ("cma_popsize", 1), ("cma_stall_generations", -1),
        ("cma_popsize_growth", 0.5),
    ],
)
def test_config_validation_names_the_field(field, value):
    with pytest.raises(ConfigError) as err:
        SamplerConfig(**{field: value})
    assert err.value.field == field and str(err.value).startswith(f"{field}: ")


def test_sigma_range_and_json_roundtrip():
    with pytest.raises(ConfigError, match="sigma_min"):
        SamplerConfig(sigma_min=0.5, sigma_max=0.1)
    cfg = SamplerConfig(n_keep=100, exponent=0, cma_popsize=12)
    assert SamplerConfig.from_json(cfg.to_json()) == cfg
    assert SamplerConfig().rel_std == 0.5 and SamplerConfig().n_random == 250


def test_from_dict_rejects_unknown_keys_with_a_suggestion():
    with pytest.raises(ConfigError, match="did you mean 'n_random'") as err:
        SamplerConfig.from_dict({"n_randm": 3}, source="m.toml")
    assert str(err.value).startswith("m.toml: n_randm: ")
