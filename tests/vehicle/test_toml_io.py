"""TOML out and back in: ``VehicleParameters.to_toml`` through ``load_parameters``, and the shared
writer ``fahv.config.dump_toml`` (tomli-w) on strings a hand-written writer gets wrong."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from fahv.config import dump_toml
from fahv.vehicle.parameters import (
    ParameterError, default_parameters, load_parameters, parameters_from_dict,
)
from fahv.vehicle.uncertainty import apply_perturbation, uncertainty_case


def _round_trip(p, tmp_path, name="out.toml"):
    path = tmp_path / name
    path.write_text(p.to_toml())
    return load_parameters(path)


def _assert_same_set(a, b):
    assert dict(a.values) == dict(b.values)            # exact: floats are written with repr
    assert a.k_ec == b.k_ec
    assert a.name == b.name
    assert dict(a.provenance) == dict(b.provenance)
    assert dict(a.perturbation) == dict(b.perturbation)
    np.testing.assert_array_equal(a.to_array(), b.to_array())


def test_default_set_round_trips(params, tmp_path):
    back = _round_trip(params, tmp_path)
    _assert_same_set(params, back)
    assert back.source == str(tmp_path / "out.toml")
    assert "SUBSTITUTE" in back.provenance["canard"]


def test_changed_set_round_trips(params, tmp_path):
    p = params.replace(m=160.123456789012, N_eta=np.arange(9.0) * 1e-3, CL_eta=(1e-300, -2.5, 0.0))
    _assert_same_set(p, _round_trip(p, tmp_path))


def test_rigid_variant_keeps_k_ec_zero(rigid, tmp_path):
    """The rigid variant's gearing (0) differs from -CL_de/CL_dc (-1): it is written and read."""
    assert rigid.k_ec == 0.0 and rigid["CL_dc"] != 0.0
    assert "k_ec = 0.0" in rigid.to_toml()
    _assert_same_set(rigid, _round_trip(rigid, tmp_path))


def test_perturbed_set_keeps_nominal_gearing_and_its_record(params, tmp_path):
    truth = apply_perturbation(params, uncertainty_case("random30", seed=7))
    assert truth.k_ec == params.k_ec != -truth["CL_de"] / truth["CL_dc"]
    back = _round_trip(truth, tmp_path)
    _assert_same_set(truth, back)
    assert isinstance(back.perturbation["CL_eta"], tuple) and len(back.perturbation["CL_eta"]) == 3
    # the record is not applied again: the numbers are the truth model's
    assert back["CL_a"] == truth["CL_a"] != params["CL_a"]


def test_nominal_set_writes_no_k_ec(params):
    data = tomllib.loads(params.to_toml())
    assert "k_ec" not in data["vehicle"] and "perturbation" not in data["meta"]
    assert data["generalized_forces"]["N_eta"] == [[0.0] * 3] * 3


def test_provenance_with_newlines_and_quotes_round_trips(params, tmp_path):
    prov = dict(params.provenance, vehicle='two lines\nwith "quotes", a backslash \\ and a tab\t')
    p = params.__class__(values=params.values, name='name with "quotes"\nand a newline',
                         provenance=prov)
    back = _round_trip(p, tmp_path)
    assert back.provenance["vehicle"] == prov["vehicle"]
    assert back.name == p.name


def test_replace_keeps_the_gearing_unless_the_lift_gearing_changes(params):
    truth = apply_perturbation(params, uncertainty_case("plus30"))
    assert truth.replace(m=200.0).k_ec == params.k_ec      # nominal gearing kept
    assert params.replace(CL_de=2 * params["CL_de"]).k_ec == pytest.approx(-2.0)
    assert params.replace(k_ec=0.25).k_ec == 0.25


def test_bad_k_ec_and_perturbation_record_are_rejected():
    data = tomllib.loads(default_parameters().to_toml())
    data["vehicle"]["k_ec"] = "minus one"
    with pytest.raises(ParameterError, match=r"key 'vehicle\.k_ec' must be a number, got str"):
        parameters_from_dict(data, source="x.toml")
    data["vehicle"]["k_ec"] = -1.0
    data["meta"]["perturbation"] = {"m": 0.3}
    with pytest.raises(ParameterError,
                       match=r"unknown key 'meta\.perturbation\.m'; allowed: \['CT_phi_a3'"):
        parameters_from_dict(data, source="x.toml")
    data["meta"]["perturbation"] = {"CL_eta": [0.1, 0.2]}
    with pytest.raises(ParameterError,
                       match=r"key 'meta\.perturbation\.CL_eta' must have length 3, got length 2"):
        parameters_from_dict(data, source="x.toml")
    data["meta"]["perturbation"] = {}
    data["provenance"] = {"vehicle": 3}
    with pytest.raises(ParameterError, match=r"'\[provenance\]' must be a table of strings"):
        parameters_from_dict(data, source="x.toml")


# ---------------------------------------------------------------------------------------------
# the shared writer


def test_dump_toml_string_with_newline_is_valid_toml():
    data = {"description": "first line\nsecond line", "name": 'say "hi" \\ now'}
    assert tomllib.loads(dump_toml(data)) == data


def test_dump_toml_nested_tables_none_and_inf():
    data = {"a": 1, "b": None, "t": {"x": (1.0, float("inf")), "skip": None,
                                     "sub": {"flag": True, "s": "x\ny"}}}
    back = tomllib.loads(dump_toml(data))
    assert back == {"a": 1, "t": {"x": [1.0, float("inf")], "sub": {"flag": True, "s": "x\ny"}}}


def test_dump_toml_rejects_what_toml_cannot_hold():
    with pytest.raises(TypeError):
        dump_toml({"x": object()})


def test_controller_settings_with_a_newline_in_the_description_round_trip(tmp_path):
    from fahv.control.settings import ControllerSettings, controller_preset

    c = controller_preset("default").replace(description="line one\nline two")
    path = tmp_path / "c.toml"
    path.write_text(c.to_toml())
    assert ControllerSettings.from_toml(path) == c
