"""Field overrides of nested frozen dataclasses (``--set a.b=1``, JSON/TOML files) and the
to_dict/from_dict round trip."""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import pytest

from stepstone.control.mpc_types import MpcConfig
from stepstone.errors import ConfigError
from stepstone.overrides import (
    apply_overrides,
    from_dict,
    load_overrides_file,
    parse_assignments,
    to_dict,
    to_toml,
)
from stepstone.stack.trot_config import TrotControllerConfig


@dataclass(frozen=True)
class Inner:
    gain: float = 1.0
    steps: int = 3
    mode: Literal["fast", "slow"] = "fast"
    level: Literal[1, 2, 3] = 1

    def __post_init__(self) -> None:
        if self.steps < 0:
            raise ConfigError(f"steps={self.steps!r} must be >= 0")


@dataclass(frozen=True)
class Outer:
    name: str = "a"
    on: bool = False
    pair: tuple[float, float] = (0.0, 1.0)
    many: tuple[int, ...] = ()
    maybe: float | None = None
    inner: Inner = field(default_factory=Inner)


def test_string_values_are_parsed_by_the_field_type() -> None:
    out = apply_overrides(
        Outer(),
        parse_assignments(
            [
                "name=b",
                "on=true",
                "pair=2.5,-1",
                "many=[1, 2, 3]",
                "maybe=0.5",
                "inner.gain=2e-3",
                "inner.steps=7",
                "inner.mode=slow",
                "inner.level=3",
            ]
        ),
    )
    assert out == Outer("b", True, (2.5, -1.0), (1, 2, 3), 0.5, Inner(2e-3, 7, "slow", 3))
    assert isinstance(out.inner.steps, int) and isinstance(out.pair[1], float)
    assert apply_overrides(out, {"maybe": "none", "on": "off", "many": ""}).maybe is None
    assert apply_overrides(out, {"many": "()"}).many == ()


def test_typed_values_and_nested_tables_from_files() -> None:
    out = apply_overrides(
        Outer(), {"inner": {"gain": 3, "level": 2}, "pair": [1, 2], "on": True, "maybe": None}
    )
    assert out.inner == Inner(gain=3.0, level=2) and out.pair == (1.0, 2.0) and out.on
    assert isinstance(out.inner.gain, float)
    assert apply_overrides(Outer(), {"inner": '{"steps": 9}'}).inner.steps == 9


def test_overrides_on_the_trot_controllers_nested_fields() -> None:
    cfg = apply_overrides(
        TrotControllerConfig(),
        parse_assignments(
            [
                "mpc_config.horizon=12",
                "mpc_config.friction_mu=0.5",
                "leg_gravity_compensation=false",
                "swing.kp=1000,1100,1200",
                "command.vx_mps=0.4",
                "mpc=convex",
            ]
        ),
    )
    assert cfg.mpc_config.horizon == 12 and cfg.mpc_config.friction_mu == 0.5
    assert cfg.leg_gravity_compensation is False and cfg.swing.kp == (1000.0, 1100.0, 1200.0)
    assert cfg.command.vx_mps == 0.4 and cfg.mpc == "convex"
    # Everything else keeps its default; the original is untouched (frozen).
    assert cfg.mpc_config.dt_s == MpcConfig().dt_s and cfg.trot == TrotControllerConfig().trot
    assert TrotControllerConfig().mpc_config.horizon == 10


@pytest.mark.parametrize(
    ("key", "message"),
    [
        ("horizn", "unknown field 'horizn' of TrotControllerConfig: valid fields are mpc, "),
        ("mpc_config.horizn", "unknown field 'mpc_config.horizn' of MpcConfig"),
        ("command.vx", "valid fields are vx_mps, vy_mps, yaw_rate_radps, height_m"),
        ("mpc_config.horizon.x", "mpc_config.horizon"),
    ],
)
def test_an_unknown_field_is_named_with_the_valid_ones(key: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message.replace("(", r"\(")):
        apply_overrides(TrotControllerConfig(), {key: "1"})


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"mpc_config.horizon": "twelve"}, "mpc_config.horizon='twelve' .* expected int"),
        ({"mpc_config.horizon": "12.5"}, "mpc_config.horizon='12.5' .* expected int"),
        ({"mpc_config.horizon": 12.0}, "mpc_config.horizon=12.0 .* expected int"),
        ({"mpc_config.dt_s": "fast"}, "mpc_config.dt_s='fast' .* expected float"),
        ({"leg_gravity_compensation": "maybe"}, "leg_gravity_compensation='maybe' .* bool"),
        ({"leg_gravity_compensation": 1}, "leg_gravity_compensation=1 .* bool"),
        ({"swing.kp": "1,2"}, r"swing.kp='1,2' .* tuple\[float, float, float\] .*3 entries"),
        ({"swing.kd": "1,x,3"}, r"swing.kd\[1\]='x' .* expected float"),
        ({"mpc": 3}, "mpc=3 .* expected str"),
        ({"mpc_config.p_weights": "oops"}, r"p_weights='oops' .* tuple\[float, ...\] \| None"),
        ({"command": "fast"}, "command='fast' .* VelocityCommand"),
    ],
)
def test_a_bad_value_names_the_field_the_value_and_the_type(
    overrides: dict[str, object], message: str
) -> None:
    with pytest.raises(ConfigError, match=message):
        apply_overrides(TrotControllerConfig(), overrides)


def test_a_literal_outside_its_choices_lists_them() -> None:
    with pytest.raises(ConfigError, match=r"inner.mode='medium' .* expected 'fast' \| 'slow'"):
        apply_overrides(Outer(), {"inner.mode": "medium"})
    with pytest.raises(ConfigError, match=r"inner\.level='4'"):
        apply_overrides(Outer(), {"inner.level": "4"})


def test_the_dataclasss_own_validation_still_runs() -> None:
    with pytest.raises(ConfigError, match="mpc_config: horizon=500 is out of range"):
        apply_overrides(TrotControllerConfig(), {"mpc_config.horizon": "500"})
    with pytest.raises(ConfigError, match="mpc='rocket' is not allowed: choose one of gvmpc"):
        apply_overrides(TrotControllerConfig(), {"mpc": "rocket"})
    with pytest.raises(ConfigError, match="inner: steps=-1 must be >= 0"):
        apply_overrides(Outer(), {"inner.steps": -1})
    # Cross-field checks see all of a level's changes at once.
    lib = TrotControllerConfig(reference="library")
    with pytest.raises(ConfigError, match="leave trot at its default"):
        apply_overrides(lib, {"trot.ds_duration_s": 0.3})
    assert apply_overrides(lib, {"trot.ds_duration_s": 0.3, "reference": "nominal"}).trot


def test_setting_a_table_both_whole_and_by_field_is_refused() -> None:
    with pytest.raises(ConfigError, match="command is set both whole and by field"):
        apply_overrides(TrotControllerConfig(), {"command.vx_mps": 0.1, "command": "{}"})


@pytest.mark.parametrize("item", ["horizon", "=3", ""])
def test_malformed_assignments(item: str) -> None:
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        parse_assignments([item])


def test_toml_and_json_files(tmp_path: Path) -> None:
    toml = tmp_path / "trot.toml"
    toml.write_text(
        'mpc = "convex"\nswing.kp = [1000, 1000, 1200]\n\n'
        "[mpc_config]\nhorizon = 12\nsolver_eps = 1e-5\n\n[command]\nvx_mps = 0.4\n"
    )
    js = tmp_path / "trot.json"
    js.write_text(
        json.dumps(
            {
                "mpc": "convex",
                "swing": {"kp": [1000, 1000, 1200]},
                "mpc_config.horizon": 12,
                "mpc_config": {"solver_eps": 1e-5},
                "command": {"vx_mps": 0.4},
            }
        )
    )
    base = TrotControllerConfig()
    a = apply_overrides(base, load_overrides_file(toml))
    b = apply_overrides(base, load_overrides_file(js))
    assert a == b
    assert a.mpc == "convex" and a.mpc_config.horizon == 12 and a.mpc_config.solver_eps == 1e-5
    assert a.swing.kp == (1000.0, 1000.0, 1200.0) and a.command.vx_mps == 0.4


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        ("c.yaml", "a: 1", r"expected a \.json or \.toml file"),
        ("c.toml", "horizon = ", "is not valid toml"),
        ("c.json", "{", "is not valid json"),
        ("c.json", "[1, 2]", "must hold a table of fields"),
    ],
)
def test_bad_files_say_what_is_wrong(tmp_path: Path, name: str, text: str, message: str) -> None:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_overrides_file(path)
    with pytest.raises(ConfigError, match="cannot be read"):
        load_overrides_file(tmp_path / "missing.toml")


def test_to_dict_from_dict_round_trip() -> None:
    cfg = apply_overrides(
        TrotControllerConfig(),
        {"mpc_config.p_weights": [1.0] * 12, "library_path": "x.npz", "swing.kd": [1, 2, 3]},
    )
    data = to_dict(cfg)
    assert data["mpc_config"]["horizon"] == 10 and data["swing"]["kd"] == [1.0, 2.0, 3.0]
    assert from_dict(TrotControllerConfig, json.loads(json.dumps(data))) == cfg
    outer = Outer(many=(4, 5), maybe=2.0, inner=Inner(mode="slow", level=2))
    assert from_dict(Outer, json.loads(json.dumps(to_dict(outer)))) == outer
    assert from_dict(Outer, {}) == Outer()  # a missing field takes its default
    with pytest.raises(ConfigError, match=r"unknown field 'inner\.gian' of Inner"):
        from_dict(Outer, {"inner": {"gian": 1.0}})
    with pytest.raises(ConfigError, match=r"inner=\[1.0\] .* expected Inner"):
        from_dict(Outer, {"inner": [1.0]})
    with pytest.raises(ConfigError, match="Outer must be a table of fields"):
        from_dict(Outer, [1.0])  # type: ignore[arg-type]


def test_to_toml_reads_back_to_the_same_configuration() -> None:
    cfg = apply_overrides(TrotControllerConfig(), {"mpc_config.horizon": 7, "swing.kp": [9] * 3})
    text = to_toml(cfg)
    assert "mpc_config.horizon = 7" in text and "# mpc_config.p_weights = none" in text
    assert apply_overrides(TrotControllerConfig(), tomllib.loads(text)) == cfg
