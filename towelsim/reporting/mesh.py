"""Does a run's outcome depend on the towel mesh? The note every report of tries carries.

A number this benchmark publishes is a result only if it does not change when the cloth is
meshed finer. ``towelsim bench convergence`` (``experiments/results/convergence/``) decides
which cloth is converged: its reference (the finest uniform mesh that agrees with the next
finer one) and the conditions that agree with the reference. Until a physics preset is one
of them (:data:`CONVERGED_PRESETS`), every report made with it says that its numbers
change with the mesh, beside the numbers: ``summary.md``, ``table_N.md``, ``compare.md``,
``bench graspability``'s ``graspability.md``, ``rl_compare``'s ``results.md``, the end of
``towelsim reproduce`` and ``towelsim compare``, and the JSON they write (``mesh``:
:func:`mesh_record`). ``experiments/results/README.md`` lists the committed runs so.
"""

from __future__ import annotations

#: physics presets whose cloth ``towelsim bench convergence`` has found converged (the
#: reference's, or one that agrees with it): the bending-corrected cloth at 1.5 cm (the
#: reference and the default) and at 1 cm (its spot check, which agrees with it). The plain
#: cloth is converged at no mesh: its 1.5 cm does not agree with its 1 cm spot check
CONVERGED_PRESETS: frozenset[str] = frozenset({"uniform_15mm_bc", "uniform_10mm_bc"})

#: where the convergence benchmark's committed report is
CONVERGENCE = "experiments/results/convergence/"


def mesh_text(physics: str | None) -> str:
    """How the preset ``physics`` meshes the towels, in words ("5 cm towels", "5 cm
    towels re-meshed to 1 cm under the gripper", "1.5 cm towels, their bending corrected
    per triangle size")."""
    from towelsim.presets import PRESETS, get_preset

    if physics is not None and physics not in PRESETS:
        return f"the `{physics}` preset's towels"
    p = get_preset(physics)
    text = f"{100 * p.mesh_spacing:g} cm towels"
    if p.top_layer is not None:
        text += f", the top {p.top_layer.towels} at {100 * p.top_layer.spacing:g} cm"
    if p.pick.refine is not None:
        text += f", re-meshed to {100 * p.pick.refine.spacing:g} cm under the gripper"
    if p.bending_correction:
        text += ", their bending corrected per triangle size"
    return text


def converged(physics: str | None) -> bool:
    """Whether ``physics``'s cloth is converged by the convergence benchmark."""
    from towelsim.presets import get_preset

    name = physics if physics is not None else get_preset(None).name
    return name in CONVERGED_PRESETS


def mesh_note(physics: str | None) -> str | None:
    """The sentence a report of tries made under ``physics`` carries (Markdown), or None
    if its cloth is converged."""
    if converged(physics):
        return None
    which = (
        f"converged: {', '.join(f'`{n}`' for n in sorted(CONVERGED_PRESETS))}"
        if CONVERGED_PRESETS
        else "no towel mesh is converged: 1.5 cm, the finest mesh with all its tries, does not "
        "agree with the 1 cm spot check"
    )
    return (
        f"**Mesh-dependent, not a result:** these tries ran on {mesh_text(physics)}, which "
        f"`towelsim bench convergence` does not find converged ({which}; "
        f"`{CONVERGENCE}`). Their numbers change when the mesh is halved, and measure "
        "the mesh as much as the planners."
    )


def mesh_record(physics: str | None) -> dict:
    """The JSON form: the mesh in words, whether it is converged, and the note."""
    return {"mesh": mesh_text(physics), "converged": converged(physics), "note": mesh_note(physics)}


def heading_lines(record: dict | None) -> list[str]:
    """The Markdown lines a report puts under its title for :func:`mesh_record` ``record``:
    the note and a blank line, or none (converged, or a report from before the record)."""
    note = (record or {}).get("note")
    return [note, ""] if note else []


def console_line(record: dict | None) -> str | None:
    """What the end of a run prints for :func:`mesh_record` ``record`` (None: converged)."""
    if not record or not record.get("note"):
        return None
    return (
        f"not a result: the cloth ({record['mesh']}) is not converged by `towelsim bench "
        "convergence`, and these numbers change when the mesh is halved"
    )
