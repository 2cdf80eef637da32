"""Every report of tries says whether its cloth is converged (``towelsim.reporting.mesh``)."""

from __future__ import annotations

from towelsim.presets import DEFAULT_PRESET, PRESETS
from towelsim.reporting import mesh


def test_every_preset_is_mesh_dependent_while_no_cloth_is_converged(monkeypatch):
    monkeypatch.setattr(mesh, "CONVERGED_PRESETS", frozenset())
    for name in PRESETS:
        note = mesh.mesh_note(name)
        assert note.startswith("**Mesh-dependent, not a result:**")
        assert "no towel mesh is converged" in note
    assert "5 cm towels" in mesh.mesh_note("coarse")
    assert mesh.mesh_text("multires") == "5 cm towels, re-meshed to 1 cm under the gripper"
    assert mesh.mesh_text(None) == mesh.mesh_text(DEFAULT_PRESET)  # None: the default
    assert mesh.mesh_text("fast") == "3 cm towels"
    assert mesh.mesh_text("mine") == "the `mine` preset's towels"
    assert mesh.mesh_text("uniform_15mm_bc") == (
        "1.5 cm towels, their bending corrected per triangle size"
    )


def test_a_converged_preset_carries_no_note_and_the_others_name_it(monkeypatch):
    monkeypatch.setattr(mesh, "CONVERGED_PRESETS", frozenset({"multires"}))
    assert mesh.mesh_note("multires") is None
    record = mesh.mesh_record("multires")
    assert record["converged"] and record["note"] is None and mesh.console_line(record) is None
    assert "converged: `multires`" in mesh.mesh_note("coarse")
    line = mesh.console_line(mesh.mesh_record("coarse"))
    assert line.startswith("not a result: the cloth (5 cm towels)")


def test_the_converged_presets_are_what_the_committed_benchmark_says():
    """The benchmark decides, not this code: while the committed convergence report names no
    reference, no preset is converged; once it names a default, that preset is converged
    and the package's default."""
    import json
    from pathlib import Path

    report = Path(__file__).resolve().parents[1] / mesh.CONVERGENCE / "convergence.json"
    decided = json.loads(report.read_text())
    if decided["reference"] is None or decided["default"] is None:
        assert mesh.CONVERGED_PRESETS == frozenset()
    else:
        assert decided["default"] in mesh.CONVERGED_PRESETS
        assert DEFAULT_PRESET == decided["default"]


def test_a_reports_heading_carries_the_note_only_when_there_is_one(monkeypatch):
    monkeypatch.setattr(mesh, "CONVERGED_PRESETS", frozenset())
    assert mesh.heading_lines(mesh.mesh_record("coarse")) == [mesh.mesh_note("coarse"), ""]
    assert mesh.heading_lines(None) == []  # a report written before the record
    monkeypatch.setattr(mesh, "CONVERGED_PRESETS", frozenset({"coarse"}))
    assert mesh.heading_lines(mesh.mesh_record("coarse")) == []
