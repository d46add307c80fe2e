"""Robot assets: the installed ``example-robot-data`` package, made readable by Drake.

Drake 1.51 reads neither STL (collision) nor COLLADA (visual) meshes. On first use we
copy the robot description files of example-robot-data into a per-user cache folder,
converting every STL mesh to OBJ and every DAE mesh to embedded glTF (which keeps the
materials, so meshcat shows the real colours) with trimesh, and rewriting the mesh
references of the URDF files. That cache folder is registered in Drake's package map
under the original package name ``example-robot-data``, so model directives use the
ordinary ``package://example-robot-data/robots/...`` URLs. No mesh is copied into the
repository.
"""

from __future__ import annotations

import importlib.metadata
import re
import shutil
from pathlib import Path

from pc_drake.errors import SceneError
from pc_drake.files import atomic_path, write_text_atomic
from pc_drake.paths import SHIPPED_MODELS_DIR, cache_dir

__all__ = ["example_robot_data_root", "converted_example_robot_data", "configure_package_map", "original_asset",
           "example_robot_data_dirs"]

_ERD = "example-robot-data"
_CONVERSION = "v2"  # bump when the conversion changes, so old caches are rebuilt
# Each URDF of example-robot-data welds its base to a link named "world"; Drake would
# weld it at the origin by itself. We drop that joint so a scene places the robot with
# an explicit ``add_weld``.
_WORLD_JOINT = re.compile(r"\s*<link name=\"world\"\s*/>\s*<joint name=\"world_joint\".*?</joint>", re.S)


def example_robot_data_root() -> Path:
    """The installed example-robot-data share folder (``.../cmeel.prefix/share/example-robot-data``)."""
    try:
        dist = importlib.metadata.distribution(_ERD)
    except importlib.metadata.PackageNotFoundError as exc:  # pragma: no cover - install problem
        raise SceneError("the 'example-robot-data' package is not installed (pip install example-robot-data)") from exc
    root = Path(str(dist.locate_file(""))) / "cmeel.prefix" / "share" / _ERD
    if not (root / "robots").is_dir():  # pragma: no cover - install problem
        raise SceneError(f"example-robot-data is installed but {root / 'robots'} is missing")
    return root


def _convert_mesh(src: Path, dst: Path) -> None:
    import trimesh

    with atomic_path(dst) as tmp:  # processes may convert concurrently: a reader never sees half a file
        if src.suffix.lower() == ".stl":
            mesh = trimesh.load(src, force="mesh")
            mesh.export(tmp, file_type="obj")
        else:  # .dae -> self-contained .gltf keeps materials and colours (Meshcat draws .gltf, not .glb)
            scene = trimesh.load(src)
            tmp.write_text(trimesh.exchange.gltf.export_gltf(scene, embed_buffers=True)["model.gltf"].decode())


def converted_example_robot_data(robot_dir: str = "ur_description") -> Path:
    """Return the cache folder that mirrors example-robot-data with Drake-readable meshes.

    Only ``robots/<robot_dir>`` is converted (lazily, once per installed version).

    Args:
        robot_dir: folder under ``robots/`` of example-robot-data to convert.
    """
    src_root = example_robot_data_root()
    version = importlib.metadata.version(_ERD)
    dst_root = cache_dir("example-robot-data", f"{version}-{_CONVERSION}")
    src = src_root / "robots" / robot_dir
    dst = dst_root / "robots" / robot_dir
    if not src.is_dir():
        raise SceneError(f"example-robot-data has no robot folder {robot_dir!r}")
    stamp = dst / ".converted"
    if stamp.exists():
        return dst_root
    for path in sorted(src.rglob("*")):
        if path.is_dir():
            continue
        rel = path.relative_to(src)
        suffix = path.suffix.lower()
        if suffix == ".stl":
            _convert_mesh(path, (dst / rel).with_suffix(".obj"))
        elif suffix == ".dae":
            _convert_mesh(path, (dst / rel).with_suffix(".gltf"))
        elif suffix == ".urdf":
            text = path.read_text()
            text = re.sub(r"(filename=\"[^\"]+)\.stl\"", r'\1.obj"', text, flags=re.I)
            text = re.sub(r"(filename=\"[^\"]+)\.dae\"", r'\1.gltf"', text, flags=re.I)
            text = _WORLD_JOINT.sub("", text)
            write_text_atomic(dst / rel, text)
        elif suffix in (".srdf", ".xml", ".yaml"):
            with atomic_path(dst / rel) as tmp:
                shutil.copyfile(path, tmp)
    write_text_atomic(stamp, version)
    return dst_root


_ERD_ROBOT = re.compile(r"package://example-robot-data/robots/([A-Za-z0-9_.-]+)/")


def example_robot_data_dirs(text: str) -> list[str]:
    """The example-robot-data robot folders (``robots/<dir>/``) that ``text`` refers to."""
    return sorted(set(_ERD_ROBOT.findall(text)))


def configure_package_map(parser, *, example_robot_data: bool = True, robot_dirs=("ur_description",),
                          package_paths: dict[str, str] | None = None) -> None:
    """Register ``pc_drake`` (this repository's ``models/``), ``example-robot-data`` and a scene's
    own packages with a parser.

    Args:
        parser: a ``pydrake.multibody.parsing.Parser``.
        example_robot_data: also register example-robot-data, its ``robot_dirs`` converted (once,
            cached per installed version) so that Drake reads their meshes.
        package_paths: package name -> folder (a scene file's ``package_paths``).
    """
    package_map = parser.package_map()
    if not package_map.Contains("pc_drake"):
        package_map.Add("pc_drake", str(SHIPPED_MODELS_DIR))
    for name, folder in (package_paths or {}).items():
        if not package_map.Contains(name):
            package_map.Add(name, str(folder))
    if example_robot_data:
        root = None
        for robot_dir in robot_dirs or ("ur_description",):
            root = converted_example_robot_data(robot_dir)
        if not package_map.Contains(_ERD):
            package_map.Add(_ERD, str(root))


def original_asset(path: str | Path) -> Path:
    """The example-robot-data file that a file of the converted cache was made from (an ``.obj``
    from its ``.stl``, a ``.gltf`` from its ``.dae``); any other path is returned as it is.

    A scene's hash covers the originals, so it does not depend on the converter's output format.
    """
    path = Path(path)
    root = cache_dir(_ERD)
    try:
        rel = path.resolve().relative_to(root.resolve())
    except ValueError:
        return path
    src = example_robot_data_root().joinpath(*rel.parts[1:])  # parts[0] is "<version>-<conversion>"
    sources = {".obj": (".stl", ".STL"), ".gltf": (".dae", ".DAE")}.get(path.suffix.lower(), ())
    for candidate in [src.with_suffix(s) for s in sources] + [src]:
        if candidate.is_file():
            return candidate
    return path
