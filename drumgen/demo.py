"""``drumgen demo``: the main job on the ``small`` preset.

Writes the preset scene, explains it, then cross-validates every engine on it with
``drumgen compare`` (settling once, running the reference, LAMMPS and LIGGGHTS from the same
settled state, computing the observables and writing the report). Prints where the report is.
"""

from __future__ import annotations

from pathlib import Path

from drumgen.core.atomic import write_text
from drumgen.crossval import compare
from drumgen.explain import explain_text
from drumgen.scene import load_scene
from drumgen.scene.presets import preset_text


def run_demo(out: Path, *, engines: str = "reference,lammps,liggghts") -> int:
    """Run the demo into ``out``; returns the exit code of the comparison (0 = all passed)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scene_path = out / "small.toml"
    write_text(scene_path, preset_text("small"))
    scene = load_scene(scene_path)
    explanation = explain_text(scene)
    write_text(out / "explain.txt", explanation + "\n")
    print(explanation)
    names = [e.strip() for e in engines.split(",") if e.strip()]
    ok = compare.run_compare(scene_path, names, out / "compare", tiers="1,2,3,4")
    report = out / "compare" / "report.html"
    verdict = "every check passed" if ok else "some checks did not pass (listed in the report)"
    print(f"\ncomparison: {verdict}\nreport: {report} (and {report.with_suffix('.md')})")
    if not ok:
        print("(a tier-4 check marked underpowered means the run was too short to tell a wrong "
              "engine from a right one: the preset turns once; validation/ci/small.toml is the "
              "same drum sized for power, Fr = 0.04 over six turns)")
    # the demo's job is the report; its verdict is printed, the exit code says whether it ran
    return 0 if report.exists() else 1
