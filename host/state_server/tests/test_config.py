"""Configuration: thesis defaults, TOML loading, validation and unknown-key rejection."""
import pytest

from state_server import config


def test_defaults_are_the_thesis_values(cfg):
    assert (cfg.arena.rows, cfg.arena.cols) == (120, 240)
    assert cfg.update.model == "increment"
    assert cfg.update.footprint_half == 6 and cfg.update.footprint_delta == 0.01
    assert cfg.update.hit_delta == 0.1 and cfg.update.hit_ceiling == 0.9
    assert cfg.update.camera_half == 6
    assert cfg.fill.every_steps == 10 and cfg.fill.min_area == 125 and cfg.fill.max_area == 800
    assert cfg.coverage.completion == 0.75


def test_toml_overrides_nested_sections(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('[arena]\ncell_cm = 2.0\n[update]\nmodel = "bayes"\n'
                 '[bayes.proximity]\ndetect = 0.8\nfalse_pos = 0.05\n[coverage]\ncompletion = 0.9\n')
    c = config.load(f)
    assert (c.arena.rows, c.arena.cols) == (60, 120)
    assert c.update.model == "bayes" and c.bayes.proximity.detect == 0.8
    assert c.coverage.completion == 0.9


@pytest.mark.parametrize("text,key", [
    ("[fill]\ntreshold = 0.5\n", "fill.treshold"),
    ("[bayes.camera]\ndetekt = 0.5\n", "bayes.camera.detekt"),
    ("[nonsense]\na = 1\n", "nonsense"),
])
def test_unknown_keys_are_rejected_by_name(tmp_path, text, key):
    f = tmp_path / "c.toml"
    f.write_text(text)
    with pytest.raises(config.ConfigError, match=f"unknown configuration key '{key}'"):
        config.load(f)


@pytest.mark.parametrize("data,key", [
    ({"update": {"model": "magic"}}, "update.model"),
    ({"coverage": {"completion": 1.5}}, "coverage.completion"),
    ({"fill": {"every_steps": 0}}, "fill.every_steps"),
    ({"arena": {"cell_cm": "1"}}, "arena.cell_cm"),
    ({"fill": {"enabled": 1}}, "fill.enabled"),
])
def test_bad_values_name_the_key(data, key):
    with pytest.raises(config.ConfigError, match=key.replace(".", r"\.")):
        config.from_dict(data)


def test_bad_toml_and_missing_file(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[arena\n")
    with pytest.raises(config.ConfigError, match="not valid TOML"):
        config.load(f)
    with pytest.raises(config.ConfigError, match="not found"):
        config.load(tmp_path / "missing.toml")


def test_dump_round_trips(tmp_path, cfg):
    f = tmp_path / "out.toml"
    f.write_text(config.dumps(cfg))
    assert config.load(f) == cfg
