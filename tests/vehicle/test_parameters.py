"""Parameter sets: the shipped default, loading from TOML, and every validation error by message."""

from __future__ import annotations

import math
import re
import tomllib
from importlib import resources

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fahv.vehicle.parameters import (
    AERO_COEFFICIENTS, LAYOUT, N_PARAMS, PARAMETER_NAMES, ParameterError, VehicleParameters,
    default_parameters, load_parameters, parameters_from_dict,
)


def _write(tmp_path, text, name="set.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _edit(text, old, new):
    """Replace one line of the shipped file (the line must exist exactly once)."""
    pattern = re.compile(rf"^{re.escape(old)}.*$", re.M)
    assert len(pattern.findall(text)) == 1, old
    return pattern.sub(new, text)


def _packaged_dict():
    ref = resources.files("fahv") / "data" / "fahv-parameters.toml"
    return tomllib.loads(ref.read_text())


# ---------------------------------------------------------------------------------------------
# the default set


def test_default_set_values_and_provenance(params):
    assert params["m"] == 147.9
    assert params["Iyy"] == 86723.0
    assert params["omega"] == (21.17, 53.92, 109.1)
    assert params["zeta"] == (0.02, 0.02, 0.02)
    assert params["CL_a"] == 4.6773
    assert params["N_a"] == (0.344491, -0.367197, -0.515993)
    assert params.k_ec == -1.0          # -CL_de/CL_dc
    assert "default" in params.name
    # provenance is data, and names the substitutes
    for group in ("vehicle", "thrust", "lift", "drag", "moment", "generalized_forces"):
        assert params.provenance[group]
    assert "SUBSTITUTE" in params.provenance["canard"]
    assert "SUBSTITUTE" in params.provenance["flexible_coupling"]
    assert params.source.endswith("fahv-parameters.toml")


def test_same_values_without_meta_and_provenance_tables(params):
    """The shared reference file has no [meta]/[provenance]; the numbers are the same."""
    data = _packaged_dict()
    del data["meta"], data["provenance"]
    other = parameters_from_dict(data, source="bare.toml")
    assert dict(other.values) == dict(params.values)
    np.testing.assert_array_equal(other.to_array(), params.to_array())
    assert other.provenance == {}


def test_flat_array_layout(params):
    p = params.to_array()
    assert p.shape == (N_PARAMS,) and p.dtype == np.float64
    for name in PARAMETER_NAMES:
        np.testing.assert_array_equal(p[LAYOUT[name]], np.ravel(params[name]))
    assert p[LAYOUT["k_ec"]][0] == params.k_ec
    # the slices tile the array without gaps or overlaps
    covered = np.zeros(N_PARAMS, int)
    for sl in LAYOUT.values():
        covered[sl] += 1
    assert np.all(covered == 1)


def test_index_constants_match_layout():
    from fahv.vehicle import parameters as mod

    for name, sl in LAYOUT.items():
        assert getattr(mod, "I_" + name.upper()) == sl.start


def test_aero_coefficients_are_the_TDLM_groups():
    assert "CL_a" in AERO_COEFFICIENTS and "CT_eta" in AERO_COEFFICIENTS
    assert "CM_dc" in AERO_COEFFICIENTS and "CD_0" in AERO_COEFFICIENTS
    for name in ("m", "Iyy", "S", "omega", "zeta", "N_a", "N_eta", "rho0"):
        assert name not in AERO_COEFFICIENTS


def test_user_file_loads(tmp_path, toml_text):
    text = _edit(toml_text, "m = ", "m = 150.0")
    p = load_parameters(_write(tmp_path, text))
    assert p["m"] == 150.0
    assert p.name == "default"                # from [meta]
    assert p.source == str(tmp_path / "set.toml")


def test_rigid_variant(rigid, params):
    assert rigid["m"] == 300.0 and rigid["Iyy"] == 5e5
    assert rigid.k_ec == 0.0
    for name in ("CT_eta", "CL_eta", "CD_eta", "CM_eta", "N_a2", "N_a", "N_de", "N_dc", "N_0"):
        assert rigid[name] == (0.0, 0.0, 0.0)
    assert rigid["N_eta"] == (0.0,) * 9
    assert rigid["CL_a"] == params["CL_a"]     # rigid aerodynamics untouched


def test_replace_and_k_ec_recomputed(params):
    p = params.replace(CL_dc=2 * params["CL_dc"])
    assert p.k_ec == pytest.approx(-0.5)
    assert params.k_ec == -1.0                  # the original is immutable
    p2 = params.replace(N_eta=np.eye(3))         # matrix: nested or flat, row-major
    assert p2["N_eta"] == (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    assert params.replace(m=np.float64(10.0))["m"] == 10.0


# ---------------------------------------------------------------------------------------------
# validation errors, matched by message


def test_unknown_key(tmp_path, toml_text):
    text = toml_text.replace("[vehicle]\n", "[vehicle]\nmass = 1.0\n")
    with pytest.raises(ParameterError, match=r"unknown key 'vehicle\.mass'; allowed in \[vehicle\]"):
        load_parameters(_write(tmp_path, text))


def test_missing_key(tmp_path, toml_text):
    text = _edit(toml_text, "Iyy = ", "")
    with pytest.raises(ParameterError, match=r"missing key 'vehicle\.Iyy'"):
        load_parameters(_write(tmp_path, text))


def test_wrong_type_scalar(tmp_path, toml_text):
    text = _edit(toml_text, "m = ", 'm = "heavy"')
    with pytest.raises(ParameterError, match=r"key 'vehicle\.m' must be a number, got str 'heavy'"):
        load_parameters(_write(tmp_path, text))


def test_wrong_type_bool(tmp_path, toml_text):
    text = _edit(toml_text, "cbar = ", "cbar = true")
    with pytest.raises(ParameterError, match=r"key 'vehicle\.cbar' must be a number, got bool"):
        load_parameters(_write(tmp_path, text))


def test_wrong_type_vector(tmp_path, toml_text):
    text = _edit(toml_text, "omega = ", "omega = 21.17")
    with pytest.raises(ParameterError,
                       match=r"key 'structure\.omega' must be a list of 3 numbers, got float"):
        load_parameters(_write(tmp_path, text))


def test_wrong_type_vector_element(tmp_path, toml_text):
    text = _edit(toml_text, "CL_eta = ", 'CL_eta = [0.1, "x", 0.2]')
    with pytest.raises(ParameterError, match=r"key 'lift\.CL_eta' must hold numbers only, got 'x'"):
        load_parameters(_write(tmp_path, text))


def test_wrong_vector_length(tmp_path, toml_text):
    text = _edit(toml_text, "omega = ", "omega = [21.17, 53.92]")
    with pytest.raises(ParameterError,
                       match=r"key 'structure\.omega' must have length 3, got length 2"):
        load_parameters(_write(tmp_path, text))


def test_wrong_matrix_shape(tmp_path, toml_text):
    text = _edit(toml_text, "N_eta = ", "N_eta = [0.0, 0.0, 0.0]")
    with pytest.raises(ParameterError,
                       match=r"key 'generalized_forces\.N_eta' must be a 3x3 list of numbers"):
        load_parameters(_write(tmp_path, text))


@pytest.mark.parametrize("value", ["0.0", "-147.9"])
def test_mass_not_positive(tmp_path, toml_text, value):
    text = _edit(toml_text, "m = ", f"m = {value}")
    with pytest.raises(ParameterError, match=r"key 'vehicle\.m' must be > 0 \(physical\), got -?0?"):
        load_parameters(_write(tmp_path, text))


def test_other_non_physical_values(tmp_path, toml_text):
    text = _edit(toml_text, "omega = ", "omega = [21.17, 0.0, 109.1]")
    with pytest.raises(ParameterError, match=r"key 'structure\.omega' must be > 0 \(physical\)"):
        load_parameters(_write(tmp_path, text))
    text = _edit(toml_text, "zeta = ", "zeta = [0.02, -0.01, 0.02]")
    with pytest.raises(ParameterError, match=r"key 'structure\.zeta' must be >= 0, got -0\.01"):
        load_parameters(_write(tmp_path, text))
    text = _edit(toml_text, "CL_a = ", "CL_a = nan")
    with pytest.raises(ParameterError, match=r"key 'lift\.CL_a' must be finite, got nan"):
        load_parameters(_write(tmp_path, text))


def test_unknown_group(tmp_path, toml_text):
    text = toml_text + "\n[bogus]\nx = 1.0\n"
    with pytest.raises(ParameterError, match=r"unknown group '\[bogus\]'; allowed:"):
        load_parameters(_write(tmp_path, text))


def test_missing_group():
    data = _packaged_dict()
    del data["atmosphere"]
    with pytest.raises(ParameterError, match=r"missing group '\[atmosphere\]'"):
        parameters_from_dict(data, source="x.toml")


def test_group_not_a_table():
    data = _packaged_dict()
    data["lift"] = 3.0
    with pytest.raises(ParameterError, match=r"'\[lift\]' must be a table"):
        parameters_from_dict(data, source="x.toml")


def test_file_not_found_and_bad_toml(tmp_path):
    with pytest.raises(ParameterError, match=r"parameter file not found: .*nope\.toml"):
        load_parameters(tmp_path / "nope.toml")
    with pytest.raises(ParameterError, match=r"not valid TOML"):
        load_parameters(_write(tmp_path, "[vehicle\nm = 1"))


def test_error_names_the_file(tmp_path, toml_text):
    path = _write(tmp_path, _edit(toml_text, "m = ", "m = -1.0"), name="mine.toml")
    with pytest.raises(ParameterError, match=re.escape(str(path))):
        load_parameters(path)


def test_dataclass_construction_errors(params):
    values = dict(params.values)
    del values["m"]
    with pytest.raises(ParameterError, match=r"missing keys \['m'\]"):
        VehicleParameters(values=values)
    values = dict(params.values, bogus=1.0)
    with pytest.raises(ParameterError, match=r"unknown parameter names \['bogus'\]"):
        VehicleParameters(values=values)


def test_replace_errors(params):
    with pytest.raises(ParameterError, match=r"unknown parameter 'mass'"):
        params.replace(mass=1.0)
    with pytest.raises(ParameterError, match=r"key 'vehicle\.m' must be > 0 \(physical\)"):
        params.replace(m=-1.0)
    with pytest.raises(ParameterError, match=r"key 'lift\.CL_eta' must have length 3, got length 2"):
        params.replace(CL_eta=[1.0, 2.0])
    with pytest.raises(ParameterError, match=r"key 'vehicle\.Iyy' must be a number, got str"):
        params.replace(Iyy="big")


def test_parameter_error_is_value_error():
    assert issubclass(ParameterError, ValueError)


@settings(max_examples=30, deadline=None)
@given(m=st.floats(min_value=1e-3, max_value=1e6), cl=st.floats(-10, 10))
def test_replace_roundtrip_through_array(m, cl):
    p = default_parameters().replace(m=m, CL_a=cl)
    arr = p.to_array()
    assert arr[LAYOUT["m"]][0] == m and arr[LAYOUT["CL_a"]][0] == cl
    assert math.isfinite(p.k_ec)
