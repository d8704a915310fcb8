"""Materials: files validate, compile to Mitsuba BSDFs in every mode, and match their sources."""

from __future__ import annotations

import itertools
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml

from pipescan.errors import ConfigError
from pipescan.materials import (
    MODELS,
    Spectrum,
    derived_rgb,
    fresnel_conductor,
    fresnel_conductor_normal,
    ggx_conductor_albedo,
    list_materials,
    load_material,
)
from pipescan.paths import materials_dir

REQUIRED = ["machined_steel", "mill_scale_steel", "rusted_steel", "pvc", "lambertian_white", "lambertian_grey"]
STEELS = ["machined_steel", "mill_scale_steel", "rusted_steel"]

# Two rows of the Fe table of Johnson & Christy (1974), as wavelength (um), n, k, copied from the
# paper's values in refractiveindex.info (database/data/main/Fe/nk/Johnson.yml).
JC_FE_617 = (0.617, 2.88, 3.05)
JC_FE_659 = (0.659, 2.92, 3.10)


# -- loading and validation ---------------------------------------------------------------
def test_required_materials_exist_and_load():
    names = list_materials()
    assert set(REQUIRED) <= set(names)
    for name in names:
        m = load_material(name)
        assert m.name == name and m.model in MODELS
        assert set(m.parameters) == set(MODELS[m.model])
        for p in m.parameters.values():
            assert p.source in m.sources or p.source.startswith(("estimate:", "definition:"))


def test_steels_use_iron_spectra_covering_visible_and_tof():
    for name in STEELS:
        m = load_material(name)
        for key in ("eta", "k"):
            s = m[key]
            assert isinstance(s, Spectrum) and s.file is not None and s.file.parent.name == "spectra"
            assert s.wavelengths_nm[0] <= 360 and s.wavelengths_nm[-1] >= 940
        assert "Johnson" in m.sources[m["eta"].source] and "5056" in m.sources[m["eta"].source]


def test_iron_table_rows_and_fresnel_at_650nm():
    """n, k at a tabulated wavelength are the published ones; R(650 nm) matches the formula."""
    m = load_material("machined_steel")
    assert m["eta"].at(659.0) == pytest.approx(2.92) and m["k"].at(659.0) == pytest.approx(3.10)
    # Independent: interpolate the two published rows linearly in wavelength, apply Fresnel.
    t = (0.650 - JC_FE_617[0]) / (JC_FE_659[0] - JC_FE_617[0])
    n = JC_FE_617[1] + t * (JC_FE_659[1] - JC_FE_617[1])
    k = JC_FE_617[2] + t * (JC_FE_659[2] - JC_FE_617[2])
    r_expected = ((n - 1) ** 2 + k**2) / ((n + 1) ** 2 + k**2)
    r = fresnel_conductor_normal(m["eta"].at(650.0), m["k"].at(650.0))
    assert abs(r - r_expected) < 1e-3
    assert abs(r - 0.531) < 0.005  # J&C Fe at 650 nm (the brief's "~0.57" is Querry 1985's Fe)
    # Machined steel is mostly conductor: its albedo is the blend of the two lobes.
    w = m["diffuse_weight"].value
    e_c = ggx_conductor_albedo(m["alpha"].value, m["eta"].at(650.0), m["k"].at(650.0))
    assert abs(m.reflectance_at(650.0) - ((1 - w) * e_c + w * m["diffuse_reflectance"].at(650.0))) < 1e-9


def test_ggx_conductor_albedo():
    n, k = 2.91, 3.09
    assert ggx_conductor_albedo(1e-4, n, k) == pytest.approx(fresnel_conductor_normal(n, k), abs=1e-5)
    assert fresnel_conductor(1.0, n, k) == pytest.approx(fresnel_conductor_normal(n, k))
    assert fresnel_conductor(0.0, n, k) == pytest.approx(1.0)
    e = [ggx_conductor_albedo(a, n, k) for a in (0.05, 0.1, 0.3, 0.6, 1.0)]
    assert all(x > y for x, y in itertools.pairwise(e))
    # Measured here with Mitsuba 3.9.1 llvm_ad_mono, GGX roughconductor, unit constant environment,
    # normal view, 8x8 px x 1024 spp: alpha 0.6 -> 0.3125, alpha 1.0 -> 0.1639.
    assert abs(e[3] - 0.3125) < 0.005 and abs(e[4] - 0.1639) < 0.005


def test_reflectance_at():
    assert load_material("lambertian_white").reflectance_at(940.0) == pytest.approx(0.88)
    assert load_material("lambertian_grey").reflectance_at(650.0) == pytest.approx(0.5)
    pvc = load_material("pvc")
    f0 = ((1.54 / 1.000277 - 1) / (1.54 / 1.000277 + 1)) ** 2
    assert pvc.reflectance_at(650.0) == pytest.approx(f0 + (1 - f0) * 0.5)
    rust = load_material("rusted_steel")
    assert rust["diffuse_reflectance"].at(650.0) == pytest.approx(0.26)
    for name in REQUIRED:
        for wl in (650.0, 940.0):
            assert 0.0 <= load_material(name).reflectance_at(wl) <= 1.0
    with pytest.raises(ValueError, match="outside"):
        rust.reflectance_at(2000.0)


# -- RGB derivation -----------------------------------------------------------------------
def test_recorded_rgb_matches_rederivation(variant):
    for name in REQUIRED:
        m = load_material(name)
        for key, rgb in derived_rgb(m).items():
            assert np.allclose(m[key].rgb, rgb, atol=1e-3), (name, key, m[key].rgb, rgb)


def test_recorded_rgb_matches_mitsuba_loading_the_spectrum(variant):
    """Independent route: Mitsuba's own spectrum plugin in the RGB variant gives the same numbers."""
    import mitsuba as mi

    m = load_material("rusted_steel")
    p = m.parameters
    refl = p["diffuse_reflectance"]
    table = {"type": "spectrum", "value": list(zip(refl.wavelengths_nm, refl.values))}
    bsdf = mi.load_dict({"type": "blendbsdf", "weight": 0.5,
                         "bsdf_0": {"type": "roughconductor", "eta": {"type": "spectrum", "filename": str(p["eta"].file)},
                                    "k": {"type": "spectrum", "filename": str(p["k"].file)}},
                         "bsdf_1": {"type": "diffuse", "reflectance": table}})
    params = mi.traverse(bsdf)
    got = {k: np.array(v).ravel() for k, v in params.items()}
    assert np.allclose(got["bsdf_0.eta.value"], p["eta"].rgb, atol=1e-3)
    assert np.allclose(got["bsdf_0.k.value"], p["k"].rgb, atol=1e-3)
    assert np.allclose(got["bsdf_1.reflectance.value"], p["diffuse_reflectance"].rgb, atol=1e-3)


# -- compiling ----------------------------------------------------------------------------
def test_bsdf_dict_shapes():
    m = load_material("rusted_steel")
    d = m.bsdf("rgb")
    assert d["type"] == "blendbsdf" and d["bsdf_0"]["type"] == "roughconductor"
    assert d["weight"] == m["diffuse_weight"].value and d["bsdf_0"]["alpha"] == m["alpha"].value
    assert d["bsdf_0"]["eta"] == {"type": "rgb", "value": list(m["eta"].rgb)}
    s = m.bsdf("spectral")
    assert s["bsdf_0"]["eta"]["filename"].endswith("fe_johnson_christy_1974_n.spd")
    assert s["bsdf_1"]["reflectance"]["type"] == "irregular"
    mono = m.bsdf("mono", wavelength_nm=650.0)
    assert mono["bsdf_0"]["eta"] == pytest.approx(m["eta"].at(650.0))
    assert mono["bsdf_1"]["reflectance"] == pytest.approx(0.26)
    with pytest.raises(ConfigError, match="mode"):
        m.bsdf("hyperspectral")


def test_every_material_loads_in_rgb(variant):
    """Each material loads as a Mitsuba BSDF whose albedo at normal incidence (Monte Carlo over
    its own importance sampling, 2^14 samples) is what the material says it reflects."""
    import drjit as dr
    import mitsuba as mi

    n = 1 << 14
    for name in list_materials():
        m = load_material(name)
        bsdf = mi.load_dict(m.bsdf("rgb"))
        assert isinstance(bsdf, mi.BSDF), name
        si = dr.zeros(mi.SurfaceInteraction3f)
        si.wi = mi.Vector3f(0, 0, 1)
        si.n = mi.Normal3f(0, 0, 1)
        si.sh_frame = mi.Frame3f(si.n)
        sampler = mi.load_dict({"type": "independent"})
        sampler.seed(0, n)
        _bs, w = bsdf.sample(mi.BSDFContext(), si, sampler.next_1d(), sampler.next_2d())
        albedo_r = float(np.mean(np.array(w)[0]))
        if m.model == "diffuse":  # cosine-sampled Lambertian: every weight is the reflectance
            assert albedo_r == pytest.approx({"lambertian_grey": 0.5, "lambertian_white": 0.88}.get(name, m.reflectance_at(650.0)), abs=1e-5)
        elif m.model == "conductor_blend":
            # the R channel is a band average, reflectance_at the 650 nm value (measured <= 0.017 apart)
            assert abs(albedo_r - m.reflectance_at(650.0)) < 0.03, (name, albedo_r)
        else:  # plastic: Mitsuba's roughplastic measured 0.475 against f0 + (1 - f0) rho = 0.523
            assert 0.4 < albedo_r < m.reflectance_at(650.0), (name, albedo_r)


_SUBPROCESS = textwrap.dedent(
    """
    import json, numpy as np, pipescan.backend as backend
    backend.ensure_llvm_path()
    import mitsuba as mi
    from pipescan.materials import list_materials, load_material
    out = {}
    for variant, mode in [("scalar_spectral", "spectral"), ("llvm_ad_spectral", "spectral"),
                          ("scalar_rgb", "rgb"), ("llvm_ad_mono", "mono")]:
        mi.set_variant(variant)
        for name in list_materials():
            mi.load_dict(load_material(name).bsdf(mode))
            assert load_material(name).bsdf(None) == load_material(name).bsdf(mode)
        out[variant] = "ok"
    mi.set_variant("scalar_spectral")   # a tiny spectral render: finite, non-negative
    scene = mi.load_dict({"type": "scene", "integrator": {"type": "path", "max_depth": 3},
        "sensor": {"type": "perspective", "fov": 30, "to_world": mi.ScalarTransform4f().look_at(
            origin=[0, 0, 2], target=[0, 0, 0], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": 4, "height": 4},
            "sampler": {"type": "independent", "sample_count": 2}},
        "env": {"type": "constant", "radiance": 1.0},
        "shape": {"type": "rectangle", "bsdf": load_material("rusted_steel").bsdf("spectral")}})
    img = np.array(mi.render(scene, seed=1))
    out["render_min"], out["render_finite"] = float(img.min()), bool(np.isfinite(img).all())
    # Mono at the laser wavelength: a unit constant environment seen at normal incidence returns
    # the surface's normal-incidence albedo, which reflectance_at(650) approximates.
    mi.set_variant("llvm_ad_mono")
    for name in ("machined_steel", "rusted_steel", "pvc"):
        scene = mi.load_dict({"type": "scene", "integrator": {"type": "path", "max_depth": 3},
            "sensor": {"type": "perspective", "fov": 10, "to_world": mi.ScalarTransform4f().look_at(
                origin=[0, 0, 2], target=[0, 0, 0], up=[0, 1, 0]),
                "film": {"type": "hdrfilm", "width": 8, "height": 8, "rfilter": {"type": "box"},
                         "pixel_format": "luminance"},
                "sampler": {"type": "independent", "sample_count": 256}},
            "env": {"type": "constant", "radiance": 1.0},
            "shape": {"type": "rectangle", "bsdf": load_material(name).bsdf("mono", 650.0)}})
        out["mono_" + name] = float(np.array(mi.render(scene, seed=2)).mean())
    print("RESULT" + json.dumps(out))
    """
)


def test_every_material_loads_in_spectral_and_mono_variants():
    """In a subprocess, so that this test process keeps its RGB variant."""
    proc = subprocess.run([sys.executable, "-c", _SUBPROCESS], capture_output=True, text=True,
                          env=dict(os.environ), timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = [x for x in proc.stdout.splitlines() if "RESULT" in x][-1]
    out = json.loads(line.split("RESULT", 1)[1])
    assert all(out[v] == "ok" for v in ("scalar_spectral", "llvm_ad_spectral", "scalar_rgb", "llvm_ad_mono"))
    assert out["render_finite"] and out["render_min"] >= 0.0
    for name in ("machined_steel", "rusted_steel"):  # conductor lobe integrated exactly: MC noise only
        assert abs(out["mono_" + name] - load_material(name).reflectance_at(650.0)) < 0.01, (name, out)
    # roughplastic loses ~9 % to masking that reflectance_at's plastic formula ignores (documented)
    r_pvc = load_material("pvc").reflectance_at(650.0)
    assert 0.85 * r_pvc < out["mono_pvc"] < r_pvc + 0.01, out


def _render_rgb(bsdf: dict, spp: int = 4):
    import mitsuba as mi

    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 3},
        "sensor": {"type": "perspective", "fov": 30,
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 2], target=[0, 0, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 8, "height": 8, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "env": {"type": "constant", "radiance": 1.0},
        "shape": {"type": "rectangle", "bsdf": bsdf},  # normal +z, towards the camera
    })
    return np.array(mi.render(scene, seed=7))


def test_tiny_render_rgb(variant):
    """Under a unit constant environment each surface returns its albedo: finite, in [0, 1]."""
    for name in ("rusted_steel", "machined_steel", "pvc"):
        img = _render_rgb(load_material(name).bsdf("rgb"))
        assert np.isfinite(img).all() and img.min() >= 0.0
        assert img.mean() <= 1.0 + 0.05, name
    # Analytic truth: a Lambertian surface under unit radiance has radiance exactly rho.
    img = _render_rgb(load_material("lambertian_white").bsdf("rgb"), spp=16)
    assert abs(img.mean() - 0.88) < 0.02


# -- bad files ----------------------------------------------------------------------------
@pytest.fixture
def mat_root(tmp_path):
    """A copy of the shipped material files, free to break."""
    root = tmp_path / "materials"
    shutil.copytree(materials_dir(), root)
    return root


def _edit(root: Path, name: str, fn) -> None:
    path = root / f"{name}.yaml"
    doc = yaml.safe_load(path.read_text())
    fn(doc)
    path.write_text(yaml.safe_dump(doc))


def _set(*keys, value):
    def fn(doc):
        d = doc
        for k in keys[:-1]:
            d = d[k]
        d[keys[-1]] = value
    return fn


def _delete(*keys):
    def fn(doc):
        d = doc
        for k in keys[:-1]:
            d = d[k]
        del d[keys[-1]]
    return fn


BAD = [
    ("rusted_steel", _set("colour", value="red"), "colour"),
    ("rusted_steel", _delete("sources"), "sources"),
    ("rusted_steel", _set("model", value="velvet"), "model"),
    ("rusted_steel", _set("parameters", "alpha", "value", value=0.0), "parameters.alpha.value"),
    ("rusted_steel", _set("parameters", "alpha", "value", value=1.5), "parameters.alpha.value"),
    ("rusted_steel", _set("parameters", "diffuse_weight", "value", value=-0.1), "parameters.diffuse_weight.value"),
    ("rusted_steel", _set("parameters", "diffuse_reflectance", "table", 3, value=[500, 1.2]),
     "parameters.diffuse_reflectance.table"),
    ("rusted_steel", _set("parameters", "diffuse_reflectance", "table", value=[[400, 0.1], [800, 0.2]]),
     "parameters.diffuse_reflectance.table"),
    ("rusted_steel", _delete("parameters", "diffuse_reflectance", "rgb"), "parameters.diffuse_reflectance.rgb"),
    ("rusted_steel", _set("parameters", "eta", "value", value=2.9), "parameters.eta"),
    ("rusted_steel", _set("parameters", "eta", "file", value="spectra/nope.spd"), "parameters.eta.file"),
    ("rusted_steel", _set("parameters", "alpha", "source", value="my friend said"), "parameters.alpha.source"),
    ("rusted_steel", _delete("parameters", "k"), "parameters.k"),
    ("rusted_steel", _set("parameters", "sheen", value={"value": 0.1, "source": "estimate: x"}), "parameters.sheen"),
    ("pvc", _set("parameters", "int_ior", "value", value=0.9), "parameters.int_ior.value"),
    ("lambertian_grey", _set("parameters", "reflectance", "value", value=1.01), "parameters.reflectance.value"),
    ("lambertian_grey", _set("name", value="grey"), "name"),
]


@pytest.mark.parametrize("name,edit,field", BAD, ids=[f"{b[0]}:{b[2]}:{i}" for i, b in enumerate(BAD)])
def test_bad_file_names_the_field(mat_root, name, edit, field):
    _edit(mat_root, name, edit)
    with pytest.raises(ConfigError) as info:
        load_material(name, root=mat_root)
    assert info.value.field == field


def test_negative_k_in_spectrum_file(mat_root):
    spd = mat_root / "spectra" / "fe_johnson_christy_1974_k.spd"
    spd.write_text(spd.read_text().replace("\n659 3.10\n", "\n659 -3.10\n"))
    with pytest.raises(ConfigError) as info:
        load_material("machined_steel", root=mat_root)
    assert info.value.field == "parameters.k.file" and info.value.value == -3.10


def test_unknown_name_lists_available(tmp_path, monkeypatch, mat_root):
    with pytest.raises(ConfigError) as info:
        load_material("stainless", root=mat_root)
    assert info.value.field == "name" and "rusted_steel" in info.value.allowed
    monkeypatch.setenv("PIPESCAN_DATA", str(mat_root.parent))  # the default root follows PIPESCAN_DATA
    (mat_root / "lambertian_grey.yaml").unlink()
    assert "lambertian_grey" not in list_materials()
    with pytest.raises(ConfigError):
        load_material("lambertian_grey")


def test_rgb_laser_mode_puts_the_laser_wavelength_in_red():
    m = load_material("rusted_steel")
    rgb, laser = m.bsdf("rgb"), m.bsdf("rgb_laser", 650.0)
    r650 = m.parameters["diffuse_reflectance"].at(650.0)
    assert laser["bsdf_1"]["reflectance"]["value"][0] == pytest.approx(r650)
    assert laser["bsdf_1"]["reflectance"]["value"][1:] == rgb["bsdf_1"]["reflectance"]["value"][1:]
    assert laser["bsdf_0"]["k"]["value"][0] == pytest.approx(m.parameters["k"].at(650.0))
    mono = m.bsdf("mono", 940.0)  # plain floats: a grey wall at 940 nm, loadable in RGB variants too
    assert mono["bsdf_0"]["k"] == pytest.approx(m.parameters["k"].at(940.0))
