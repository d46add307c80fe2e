"""A scene's fingerprint: the hash that every trained model, roadmap and SADF is keyed by.

It covers everything a trained artifact depends on: the scene file, every model file its
directives load, the SRDF, every mesh of the collision geometry the plant loaded (for converted
example-robot-data meshes, the original file) and the manifold mesh. A file that cannot be read
is a ``SceneError``, never skipped.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import TYPE_CHECKING

from pc_drake.errors import SceneError, first_line
from pc_drake.scene.assets import original_asset

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["scene_hash", "directive_file_urls"]


def scene_hash(scene: Scene) -> str:
    """SHA-256 (16 hex digits) of everything a model trained on ``scene`` depends on."""
    digest = hashlib.sha256(scene.config.text.encode())
    files = [_resolve_file(scene, url) for url in directive_file_urls(scene.config.directives)]
    if scene.config.robot.srdf:
        files.append(scene._srdf_path())
    for path in files:
        digest.update(_read(scene, path))
    for blob in sorted(hashlib.sha256(b).hexdigest() for b in _collision_mesh_bytes(scene)):
        digest.update(blob.encode())
    if scene.surface is not None:
        digest.update(_read(scene, scene._manifold_path()))
    return digest.hexdigest()[:16]


def directive_file_urls(directives: list[dict]) -> list[str]:
    """The model files (URLs or paths) that model directives add."""
    urls = []
    for item in directives:
        add_model = item.get("add_model") if isinstance(item, dict) else None
        if isinstance(add_model, dict) and "file" in add_model:
            urls.append(str(add_model["file"]))
    return urls


def _resolve_file(scene: Scene, url: str) -> Path:
    if "://" not in url:
        return Path(url)
    try:
        return Path(scene._parser.package_map().ResolveUrl(url))
    except Exception as exc:  # noqa: BLE001 - Drake's unknown-package error
        raise SceneError(f"{scene.config.path}: cannot resolve {url}: {first_line(exc)}") from None


def _read(scene: Scene, path: Path) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise SceneError(f"{scene.config.path}: cannot read {path} to hash the scene: {first_line(exc)}") from None


def _collision_mesh_bytes(scene: Scene) -> list[bytes]:
    """The contents of every mesh file behind the plant's collision (proximity) geometry."""
    from pydrake.geometry import Convex, Mesh, Role


    inspector = scene.diagram.scene_graph().model_inspector()
    out, seen = [], set()
    for gid in inspector.GetAllGeometryIds(Role.kProximity):
        shape = inspector.GetShape(gid)
        if not isinstance(shape, (Mesh, Convex)):
            continue
        source = shape.source()
        if not source.is_path():  # a mesh held in memory: its own contents
            contents = source.in_memory().mesh_file.contents()
            out.append(contents if isinstance(contents, bytes) else str(contents).encode("utf-8", "surrogateescape"))
            continue
        path = original_asset(source.path())
        if path not in seen:
            seen.add(path)
            out.append(_read(scene, path))
    return out
