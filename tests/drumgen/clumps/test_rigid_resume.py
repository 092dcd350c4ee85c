"""LAMMPS rigid clumps (``grains.clump_body = "rigid"``, ``fix rigid/small``) interrupted after a
checkpoint and continued with ``drumgen run --resume``, against runs that were not interrupted.

30 rigid clumps of the preset, settled (0.2 s), in the drum turning at 3 rad/s; 600 steps with
restart files every 200; the interrupted run stops at step 450 (a user template's ``quit``) and
resumes from the restart file of step 400.

Not bitwise against one uninterrupted ``run 600`` (measured: 1.0e-7 R at step 600), and not
because of the rigid bodies: LAMMPS runs its setup at every run start, after ``read_restart`` as
between two ``run`` commands of one process, and the setup's force evaluation sees the
full-step velocities v(n), where a continuing run's force at step n saw the half-step v(n - 1/2)
(LAMMPS's read_restart docs: granular pair styles do not restart exactly); every velocity-
dependent force changes once by γ m_eff (dt/2) a(n). The same holds for spheres in contact
(measured on the 40-grain sphere drum of tests/drumgen/test_compare.py, settled: 1.2e-5 R
200 steps after the restart). fix rigid/small also re-derives its bodies from the atoms at
setup (round-off only). Hence three checks:

1. bitwise: the resumed run equals a run split at the checkpoint in one process (``run 400
   upto`` then ``run 600 upto``): the restart files carry the whole state (atoms, time, the
   ring's ``fix move`` origin), and the run boundary is the same in both;
2. without dashpots (γ_N = 0, grains and wall), the resumed run equals the uninterrupted one to
   round-off (the re-derived bodies): ≤ 1e-12 R;
3. with the scene's dashpots, the resumed run stays within the first-order estimate of the
   setup's dashpot error (:func:`setup_error_estimate`: 1.1e-4 R here, a loose bound, 1000x the
   measured 1.0e-7 R) of the uninterrupted run; a resume that lost state (the ring's origin,
   the bodies' velocities: ~0.1 m/s over 200 steps, 5e-2 R) would be far outside it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import clump_support as cs

from drumgen import dumps
from drumgen.cli import main
from drumgen.crossval.runs import with_updates
from drumgen.engines import lammps, rundir
from drumgen.engines.settle import start_state
from drumgen.scene import Scene

pytestmark = pytest.mark.lammps

STEPS, CHECKPOINT, CUT, EVERY = 600, 400, 450, 100
COLUMNS = ("x", "y", "vx", "vy", "omegaz")


def _scene() -> Scene:
    return cs.small_drum(30, steps=STEPS, grains__clump_body="rigid", drum__omega=-3.0,
                         run__checkpoint_every=200, outputs__dump_every=EVERY,
                         outputs__observables=[],
                         outputs__columns=["vx", "vy", "omegaz", "fx", "fy"],
                         settle__duration=0.2, settle__ke_per_grain=1e-12)


def _template(root: Path, name: str, run_block: str) -> Path:
    d = root / f"tpl-{name}" / "lammps"
    d.mkdir(parents=True)
    (d / "in.drum.j2").write_text('{% extends "lammps/base.j2" %}\n{% block run %}\n'
                                  + run_block + "{% endblock %}\n")
    return d.parent


def _runs(scene: Scene, root: Path, packing=None, *, cli: bool) -> dict[str, Path]:  # type: ignore[no-untyped-def]
    """The uninterrupted run, the run split at the checkpoint, and the interrupted run
    continued (by ``drumgen run --resume`` with ``cli``, else by ``lammps.run(resume=True)``,
    what the CLI calls)."""
    restart = f"restart 200 {lammps.RESTART_FILES[0]} {lammps.RESTART_FILES[1]}\n"
    split = _template(root, "split", f"{restart}run {CHECKPOINT} upto\nrun {STEPS} upto\n")
    cut = _template(root, "cut", f"{restart}run {CUT} upto\nquit\n")
    out = {k: root / k for k in ("full", "split", "resumed")}
    if packing is None:  # the engine is handed its start state, as the CLI does
        packing = start_state(scene)
    lammps.run(scene, out["full"], progress=False, packing=packing)
    assert lammps.run(scene, out["split"], progress=False, packing=packing,
                      templates=split)["completed"]
    m = lammps.run(scene, out["resumed"], progress=False, packing=packing, templates=cut)
    assert m["completed"] is False
    if cli:
        assert main(["run", "--resume", str(out["resumed"]), "--engine", "lammps",
                     "--quiet"]) == 0
    else:
        lammps.run(scene, out["resumed"], resume=True, progress=False, packing=packing)
    m = rundir.read_manifest(out["resumed"])
    assert m["completed"]
    assert m["steps"] == STEPS
    assert m["resumed_from"] == [CHECKPOINT]
    return out


def _frames(run_dir: Path) -> dict[int, dict[str, np.ndarray]]:
    out = {}
    with dumps.read(run_dir / "dump.drum") as traj:
        for f in traj:
            out[int(f.step)] = {c: np.asarray(f[c], dtype=float) for c in
                                ("type", "mol", "radius", "mass", "fx", "fy", *COLUMNS)
                                if c in f}
    return out


def _max_dx(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> float:
    g = a["mol"] > 0
    return float(np.hypot(a["x"] - b["x"], a["y"] - b["y"])[g].max())


def setup_error_estimate(scene: Scene, frame: dict[str, np.ndarray], run_dir: Path,
                         steps: int) -> float:
    """First-order estimate (m) of how far a run whose setup at the checkpoint step n sees the
    full-step velocities v(n) drifts from a continuing run (whose force at n saw v(n - 1/2)),
    ``steps`` steps later. ``frame``: the continuing run's dump at n with the forces f(n).

    Each sphere's velocity differs by v(n) - v(n - 1/2) = (dt/2) a_i(n), a_i = F/M + α ẑ × d_i
    - ω² d_i of its body (F, τ: sums of the spheres' f; α = τ/I, I = Σ m |d|² + Σ 2/5 m r² as
    fix rigid/small has it). A contact's dashpot force changes by γ m_eff n·Δv_rel, at most
    γ_max M_b dt a_max (m_eff ≤ M_b); a body with z contacts gets ΔF ≤ z γ_max M_b dt a_max
    and Δτ ≤ (d_max + r_max) ΔF, which the first half kick turns into a sphere velocity error
    ≤ (dt/2) ΔF/M_b (1 + M_b (d_max + r_max)²/I_b). Carried unchanged for ``steps`` steps (the
    overdamped contacts damp it; growth over a few hundred steps is not modelled) that is a
    position error ≤ steps dt Δv."""
    from scipy.spatial import cKDTree

    dt = scene.run.dt
    g = frame["mol"] > 0
    mol = frame["mol"].astype(int)
    x = np.column_stack([frame["x"], frame["y"]])
    m, r = frame["mass"], frame["radius"]
    f = np.column_stack([frame["fx"], frame["fy"]])
    a_max, rot, z_max = 0.0, 0.0, 0
    pairs = cKDTree(x).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    touch = (np.hypot(*(x[i] - x[j]).T) < r[i] + r[j]) & (mol[i] != mol[j])
    i, j = i[touch], j[touch]
    for b in np.unique(mol[g]):
        s = np.flatnonzero(mol == b)
        big_m = m[s].sum()
        xc = (m[s, None] * x[s]).sum(axis=0) / big_m
        d = x[s] - xc
        inertia = float((m[s] * (d * d).sum(axis=1)).sum() + (0.4 * m[s] * r[s] ** 2).sum())
        force = f[s].sum(axis=0)
        alpha = float((d[:, 0] * f[s, 1] - d[:, 1] * f[s, 0]).sum()) / inertia
        omega = float(frame["omegaz"][s].mean())
        acc = force / big_m + alpha * np.column_stack([-d[:, 1], d[:, 0]]) - omega**2 * d
        a_max = max(a_max, float(np.hypot(*acc.T).max()))
        arm = float(np.hypot(*d.T).max() + r[s].max())
        rot = max(rot, big_m * arm**2 / inertia)
        z_max = max(z_max, int(np.isin(i, s).sum() + np.isin(j, s).sum()))
    gamma_max = 0.0
    for line in (run_dir / "contact.in").read_text().splitlines():
        toks = line.split()
        if toks and toks[0] == "pair_coeff" and "hooke" in toks:
            gamma_max = max(gamma_max, float(toks[toks.index("hooke") + 2]))
    dv = 0.5 * dt * z_max * gamma_max * dt * a_max * (1.0 + rot)
    return steps * dt * dv


@pytest.fixture(scope="module")
def damped(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    from drumgen.engines.settle import start_state

    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("DRUMGEN_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))
        scene = _scene()
        root = tmp_path_factory.mktemp("rigid-resume")
        runs = _runs(scene, root, cli=True)
        return scene, runs, start_state(scene)  # the settled state, from the cache


def test_resume_equals_a_run_split_at_the_checkpoint_bitwise(damped) -> None:  # type: ignore[no-untyped-def]
    _, runs, _ = damped
    split, resumed = _frames(runs["split"]), _frames(runs["resumed"])
    assert sorted(split) == sorted(resumed) == list(range(0, STEPS + 1, EVERY))
    for step in sorted(split):
        cols = ("x", "y") if step == CHECKPOINT else COLUMNS
        # at the checkpoint itself the resumed run's frame is written after its setup, where
        # fix rigid/small has set the atoms' velocities from the re-derived bodies (a few ulp);
        # the split run's frame was written before its second setup
        for c in cols:
            assert np.array_equal(split[step][c], resumed[step][c]), (step, c)


def test_resume_against_the_uninterrupted_run(damped) -> None:  # type: ignore[no-untyped-def]
    scene, runs, _ = damped
    full, resumed = _frames(runs["full"]), _frames(runs["resumed"])
    r_bar = scene.grains.mean_radius()
    for step in range(0, CHECKPOINT + 1, EVERY):  # the same run up to the checkpoint
        assert np.array_equal(full[step]["x"], resumed[step]["x"])
    est = setup_error_estimate(scene, full[CHECKPOINT], runs["full"], STEPS - CHECKPOINT)
    dx = _max_dx(full[STEPS], resumed[STEPS])
    print(f"resumed vs uninterrupted at step {STEPS}: max |dx| = {dx / r_bar:.3g} R; "
          f"first-order estimate of the setup's dashpot error {est / r_bar:.3g} R")
    assert dx > 0.0  # not bitwise: LAMMPS's setup (module docstring)
    assert dx <= est


def test_without_dashpots_resume_is_exact_to_round_off(damped, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """γ_N = 0 for grains and wall: no velocity-dependent force, so what is left is fix
    rigid/small re-deriving its bodies (centre of mass, principal axes, body-frame offsets) from
    the restored atoms: a few ulp of the positions, which the contacts amplify over 200 steps
    (measured 9.7e-14 R); bound 1e-12 R, the round-off bound of tier 3 (whose rigid grains
    reach 1.6e-12 R after 1000 steps)."""
    scene, _, packing = damped
    undamped = with_updates(scene, contact={"gamma_n": 0.0}, drum={
        "wall_contact": {**scene.drum.wall_contact.model_dump(mode="json"), "gamma_n": 0.0}})
    runs = _runs(undamped, tmp_path, packing, cli=False)
    full, resumed = _frames(runs["full"]), _frames(runs["resumed"])
    r_bar = scene.grains.mean_radius()
    dx = max(_max_dx(full[s], resumed[s]) for s in range(CHECKPOINT, STEPS + 1, EVERY))
    print(f"undamped: resumed vs uninterrupted, max |dx| after the checkpoint = "
          f"{dx / r_bar:.3g} R")
    assert dx <= 1e-12 * r_bar
