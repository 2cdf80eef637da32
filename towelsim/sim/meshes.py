"""The towels of a pile as triangle meshes (trimesh), with their ids: ground truth for
perception work (instance segmentation, pose and shape estimation of cloth).

Each towel in the pile becomes one ``trimesh.Trimesh`` in the world frame (metres): its
flex vertices as they lie and its cloth triangles, the same surface the camera renders and
the pinch model's capture test reads. :func:`export_meshes` writes one file per towel,
``towel_<id>.<format>``, where ``id`` is the towel's index in the scene (the id of
``segmentation.png`` minus one, as in ``scene.json``).
"""

from __future__ import annotations

from pathlib import Path

from towelsim.errors import ConfigError

#: formats ``towelsim scene --meshes`` writes (trimesh's exporters)
MESH_FORMATS = ("obj", "ply", "glb")


def towel_meshes(scene) -> dict[int, object]:
    """Towel id -> ``trimesh.Trimesh`` of every towel in the pile (``scene.in_pile``)."""
    import trimesh

    meshes = {}
    for i in sorted(scene.in_pile):
        mesh = trimesh.Trimesh(scene.vertices(i), scene.triangles(i), process=False)
        mesh.metadata["towel_id"] = int(i)
        mesh.metadata["towel_kind"] = scene.cfg.towel
        meshes[int(i)] = mesh
    return meshes


def export_meshes(scene, out: Path, fmt: str = "obj") -> dict[int, str]:
    """Write every towel of the pile to ``out/towel_<id>.<fmt>``; returns id -> file name
    (relative to ``out``)."""
    if fmt not in MESH_FORMATS:
        raise ConfigError(f"mesh format must be one of {MESH_FORMATS}, got {fmt!r}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = {}
    for i, mesh in towel_meshes(scene).items():
        name = f"towel_{i:02d}.{fmt}"
        mesh.export(out / name)
        written[i] = name
    return written
