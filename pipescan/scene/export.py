"""Exporting a built network: PLY, OBJ, GLB (trimesh), and a Mitsuba scene (dict and XML).

The Mitsuba XML references one PLY per material (``<name>.<material>.ply``) beside it by its
absolute path, so it opens directly in Mitsuba (``mitsuba scene.xml`` or ``mi.load_file``) and can
be ``<include>``d from a scene in any folder (re-export after moving the folder). A material named
by file path gets a safe label (:func:`pipescan.materials.material_id`) in file and shape names. Faces keep the builder's
orientation: inner-wall normals point into the bore. ``face_normals`` is on, so each facet shades
flat; at the default 0.01 mm chord tolerance facet normals are within ``pi / n_around`` (about 1°)
of the true normal.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from ..io import atomic_path, write_text
from .network import Network


def _tm(vertices, faces):
    import trimesh

    return trimesh.Trimesh(vertices, faces, process=False)


def export_meshes(net: Network, out_dir, formats=("ply", "obj", "glb")) -> list[Path]:
    """Write the whole wall mesh in each format; return the paths written."""
    out_dir = Path(out_dir)
    m = net.mesh
    tm = _tm(m.vertices, m.faces)
    paths = []
    for fmt in formats:
        p = out_dir / f"{net.name}.{fmt}"
        with atomic_path(p) as tmp:
            tm.export(tmp, file_type=fmt)
        paths.append(p)
    return paths


def material_meshes(net: Network):
    """Yield ``(material, vertices, faces)`` for each material of the wall."""
    m = net.mesh
    for i, mat in enumerate(m.materials):
        mask = m.face_material == i
        if mask.any():
            V, F = m.submesh(mask)
            yield mat, V, F


def mitsuba_shapes(net: Network, mode: str | None = None, wavelength_nm: float = 650.0) -> dict:
    """Mitsuba ``Mesh`` objects for the wall, one per material with its BSDF, built in memory.

    ``mode`` and ``wavelength_nm`` go to :meth:`pipescan.materials.Material.bsdf` (``rgb_laser``:
    R at the laser's wavelength; ``mono``: every value at the wavelength). The result can be placed
    straight into a scene dict for ``mi.load_dict``.
    """
    from ..materials import load_material
    from ..raycast import mitsuba_mesh

    from ..materials import material_id

    return {
        f"wall_{material_id(mat)}": mitsuba_mesh(f"wall_{material_id(mat)}", V, F, load_material(mat).bsdf(mode, wavelength_nm))
        for mat, V, F in material_meshes(net)
    }


def mitsuba_scene_dict(net: Network, ply_dir, mode: str = "rgb") -> dict:
    """A Mitsuba scene dict referencing the per-material PLY files in ``ply_dir``."""
    from ..materials import load_material, material_id

    scene = {"type": "scene"}
    for mat, _, _ in material_meshes(net):
        scene[f"wall_{material_id(mat)}"] = {
            "type": "ply",
            "filename": str(Path(ply_dir) / f"{net.name}.{material_id(mat)}.ply"),
            "face_normals": True,
            "bsdf": load_material(mat).bsdf(mode),
        }
    return scene


def _xml_value(name, v, indent):
    pad = " " * indent
    if isinstance(v, bool):
        return f'{pad}<boolean name="{name}" value="{str(v).lower()}"/>'
    if isinstance(v, (int, float, np.floating)):
        return f'{pad}<float name="{name}" value="{float(v)!r}"/>'
    if isinstance(v, str):
        tag = "string"
        return f"{pad}<{tag} name={quoteattr(name)} value={quoteattr(v)}/>"
    if isinstance(v, dict) and v.get("type") == "rgb":
        c = v["value"]
        c = [c] * 3 if isinstance(c, (int, float)) else c
        return f'{pad}<rgb name="{name}" value="{", ".join(repr(float(x)) for x in c)}"/>'
    if isinstance(v, dict) and v.get("type") == "spectrum":
        if "filename" in v:
            return f'{pad}<spectrum name="{name}" filename={quoteattr(str(v["filename"]))}/>'
        if "value" in v and isinstance(v["value"], (int, float)):
            return f'{pad}<spectrum name="{name}" value="{float(v["value"])!r}"/>'
        pairs = v.get("value") or list(zip(v["wavelengths"], v["values"]))
        return f'{pad}<spectrum name="{name}" value="{", ".join(f"{w:g}:{x:g}" for w, x in pairs)}"/>'
    if isinstance(v, dict):
        return _xml_plugin(name, v, indent)
    raise TypeError(f"cannot write {name}={v!r} to Mitsuba XML")


def _xml_plugin(name, d, indent):
    pad = " " * indent
    t = d["type"]
    tag = "bsdf" if t in ("diffuse", "roughconductor", "conductor", "blendbsdf", "plastic", "roughplastic", "twosided") else (
        "shape" if t in ("ply", "obj") else "emitter" if t in ("spot", "point", "constant") else "texture"
    )
    attr = "" if name is None or name.startswith(("bsdf", "wall")) else f" name={quoteattr(name)}"
    lines = [f'{pad}<{tag} type="{t}"{attr}>']
    for k, v in d.items():
        if k == "type":
            continue
        lines.append(_xml_value(k, v, indent + 4))
    lines.append(f"{pad}</{tag}>")
    return "\n".join(lines)


def export_mitsuba(net: Network, out_dir, mode: str = "rgb", final_dir=None) -> Path:
    """Write per-material PLYs and ``<name>.xml`` (a Mitsuba 3 scene) into ``out_dir``.

    The XML names the PLYs by absolute path in ``final_dir`` (default ``out_dir``): pass the folder
    the files will be moved to when ``out_dir`` is a temporary one.
    """
    from ..materials import material_id

    out_dir = Path(out_dir).resolve()
    for mat, V, F in material_meshes(net):
        p = out_dir / f"{net.name}.{material_id(mat)}.ply"
        with atomic_path(p) as tmp:
            _tm(V, F).export(tmp, file_type="ply")
    # absolute: the XML can be included from anywhere
    scene = mitsuba_scene_dict(net, Path(final_dir).resolve() if final_dir is not None else out_dir, mode)
    body = [_xml_plugin(k, v, 4) for k, v in scene.items() if k != "type"]
    xml = '<scene version="3.0.0">\n' + "\n".join(body) + "\n</scene>\n"
    p = out_dir / f"{net.name}.xml"
    write_text(p, xml)
    return p
