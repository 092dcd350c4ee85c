"""The runtime watch on synthetic states: each violation is found with a one-line message naming
the step, the grain and the quantity; a clean state passes; the dump tail reads complete
frames only; the output monitor catches NaN thermo rows."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drumgen.dumps import DumpWriter
from drumgen.engines import watch as w
from drumgen.model.packing import make_packing
from drumgen.scene import scene_from_dict

R = 1e-3
Y = 316227.76601683796


def _scene(grains, *, wall="smooth", gravity=9.81, omega=0.0, radius=0.01, law="paper"):  # type: ignore[no-untyped-def]
    d = {
        "name": "watch", "seed": 1, "gravity": gravity,
        "drum": {"radius": radius, "omega": omega, "wall": wall},
        "grains": {"model": "spheres", "density": 2500.0, "shape_2d": "sphere",
                   "explicit": grains, "allow_initial_overlap": True},
        "contact": {"law": law, "youngs": Y, "gamma_n": 1.5e4, "gamma_s": 3e4, "mu": 0.5},
        "run": {"dt": 1e-6, "steps": 100},
    }
    if wall != "none":
        d["drum"]["wall_contact"] = {"youngs": Y, "gamma_n": 1.5e4, "gamma_s": 3e4, "mu": 0.5}
    if wall == "rough":
        d["drum"]["wall_sphere_radius"] = 5e-4
    return scene_from_dict(d)


def _pair_scene(**kw):  # type: ignore[no-untyped-def]
    grains = [{"x": -0.002, "y": -0.005, "radius": R}, {"x": 0.002, "y": -0.005, "radius": R}]
    return _scene(grains, **kw)


def _state(pk, **over):  # type: ignore[no-untyped-def]
    arrays = {"id": pk.id, "x": pk.x.copy(), "y": pk.y.copy(), "vx": pk.vx.copy(),
              "vy": pk.vy.copy(), "omegaz": pk.omegaz.copy()}
    for k, v in over.items():
        arrays[k] = v
    return arrays


def test_clean_state_passes_and_is_described() -> None:
    scene = _pair_scene()
    pk = make_packing(scene)
    watch = w.Watch(scene, pk)
    assert watch.check(10, _state(pk)) is None
    d = watch.describe("test")
    assert d["checks"] == ["finite", "inside_drum", "overlap", "energy"]
    assert d["thresholds"]["overlap_fraction"] == w.OVERLAP_FRACTION
    assert d["failure"] is None
    assert d["states_checked"] == 1


@pytest.mark.parametrize("column", ["x", "vy", "omegaz"])
def test_nan_or_inf_names_step_grain_and_column(column: str) -> None:
    scene = _pair_scene()
    pk = make_packing(scene)
    bad = _state(pk)[column].copy()
    bad[1] = math.nan if column != "vy" else math.inf
    msg = w.Watch(scene, pk).check(1234, _state(pk, **{column: bad}))
    assert msg is not None
    assert "\n" not in msg
    assert msg.startswith("watch: step 1234: grain 2: ")
    assert f"{column} = " in msg
    assert "not finite" in msg


def test_grain_outside_the_drum() -> None:
    scene = _pair_scene()
    pk = make_packing(scene)
    y = pk.y.copy()
    # R_drum - R_i + 0.25 R_i = 0.00925 m: 0.0093 m is beyond, 0.0092 m is not
    y[0] = -0.0092
    assert w.Watch(scene, pk).check(5, _state(pk, y=y, x=np.array([0.0, 0.002]))) is None
    y[0] = -0.0093
    msg = w.Watch(scene, pk).check(5, _state(pk, y=y, x=np.array([0.0, 0.002])))
    assert msg is not None
    assert msg.startswith("watch: step 5: grain 1: distance from the drum axis 0.0093 m")
    assert "outside the drum" in msg


def test_no_wall_means_inside_the_box() -> None:
    scene = _pair_scene(wall="none", gravity=0.0)
    pk = make_packing(scene)
    x = pk.x.copy()
    x[1] = 0.0101  # the box is the drum's square, +-0.01 m
    msg = w.Watch(scene, pk).check(3, _state(pk, x=x))
    assert msg is not None
    assert msg.startswith("watch: step 3: grain 2: position")
    assert "outside the box" in msg


def test_deep_overlap_names_both_grains() -> None:
    scene = _pair_scene(gravity=0.0)
    pk = make_packing(scene)
    # overlap 0.2 R passes, 0.3 R does not (limit 0.25 of the smaller radius)
    for xi, bad in ((0.2 * R, False), (0.3 * R, True)):
        x = np.array([-(R - xi / 2), R - xi / 2])
        y = np.array([-0.005, -0.005])
        msg = w.Watch(scene, pk).check(8, _state(pk, x=x, y=y, vx=np.zeros(2)))
        assert (msg is not None) == bad, msg
    assert msg is not None
    assert msg.startswith("watch: step 8: grains 1 and 2: overlap 0.0003 m")
    assert "0.3 R_min > 0.25 R_min" in msg


def test_energy_above_the_work_bound() -> None:
    """Two grains at rest with no gravity: the budget is 0 (+ the absolute floor); a grain
    moving at 1 mm/s breaks it and is named."""
    scene = _pair_scene(gravity=0.0)
    pk = make_packing(scene)
    vx = np.array([0.0, 1e-3])
    msg = w.Watch(scene, pk).check(42, _state(pk, vx=vx))
    assert msg is not None
    assert msg.startswith("watch: step 42: grain 2: kinetic energy")
    assert "work bound" in msg


def test_potential_energy_released_is_in_the_budget() -> None:
    """A grain that fell by h may move at up to sqrt(2 g h) (+1 % tolerance), not faster."""
    scene = _pair_scene()
    pk = make_packing(scene)
    h = 1e-3
    y = pk.y.copy()
    y[0] -= h
    v = math.sqrt(2 * 9.81 * h)
    ok = w.Watch(scene, pk).check(1, _state(pk, y=y, vy=np.array([-v, 0.0]), omegaz=np.zeros(2)))
    assert ok is None
    fast = w.Watch(scene, pk).check(1, _state(pk, y=y, vy=np.array([-1.02 * v, 0.0]),
                                             omegaz=np.zeros(2)))
    assert fast is not None
    assert "grain 1: kinetic energy" in fast


def test_initial_elastic_energy_is_in_the_budget() -> None:
    """Grains placed overlapping by 0.1 R may convert 2/5 Y xi^(5/2) into kinetic energy."""
    xi = 0.1 * R
    grains = [{"x": -(R - xi / 2), "y": 0.0, "radius": R}, {"x": R - xi / 2, "y": 0.0, "radius": R}]
    scene = _scene(grains, wall="none", gravity=0.0)
    pk = make_packing(scene)
    e = 0.4 * Y * xi**2.5
    watch = w.Watch(scene, pk)
    assert watch.eel0 == pytest.approx(e, rel=1e-9)  # float64 evaluation of the same formula
    m = pk.mass[0]
    v = math.sqrt(e / m)  # both grains at v: KE = m v^2 = e
    x = np.array([-0.002, 0.002])
    assert watch.check(1, _state(pk, x=x, vx=np.array([-v, v]))) is None
    msg = w.Watch(scene, pk).check(1, _state(pk, x=x, vx=np.array([-1.01 * v, 1.01 * v])))
    assert msg is not None
    assert "kinetic energy" in msg


def test_wall_work_of_a_turning_drum() -> None:
    """A grain pressing on a turning wall may gain energy from it: the exact ledger value (as
    the reference passes it) allows what the bare budget would not."""
    grains = [{"x": 0.0, "y": -(0.01 - R + 1e-6), "radius": R}]
    scene = _scene(grains, omega=2.0)
    pk = make_packing(scene)
    v = 0.01
    state = _state(pk, vx=np.array([v]))
    ke = 0.5 * pk.mass[0] * v * v
    assert w.Watch(scene, pk).check(1000, state) is not None
    watch = w.Watch(scene, pk)
    assert watch.check(1000, state, wall_work_J=1.5 * ke) is None
    assert watch.describe("t")["wall_work"] == "energy ledger (exact)"


def test_lost_atoms() -> None:
    scene = _pair_scene()
    pk = make_packing(scene)
    st = _state(pk)
    st = {k: np.asarray(v)[:1] for k, v in st.items()}
    msg = w.Watch(scene, pk).check(77, st)
    assert msg is not None
    assert msg.startswith("watch: step 77: grain 2: atom count = 1")


def test_rough_wall_spheres_may_overlap_each_other() -> None:
    """Wall spheres overlap their neighbours by construction: no violation from them."""
    scene = _scene([{"x": 0.0, "y": -0.005, "radius": R}], wall="rough")
    pk = make_packing(scene)
    assert (~pk.grain_mask).sum() > 10
    assert w.Watch(scene, pk).check(1, _state(pk)) is None


def test_first_violation_is_kept() -> None:
    scene = _pair_scene()
    pk = make_packing(scene)
    watch = w.Watch(scene, pk)
    vx = np.array([math.nan, 0.0])
    first = watch.check(1, _state(pk, vx=vx))
    assert watch.check(2, _state(pk)) == first
    assert watch.failure == first


def test_monitor_catches_nan_in_thermo(tmp_path: Path) -> None:
    scene = _pair_scene()
    pk = make_packing(scene)
    mon = w.EngineMonitor(w.Watch(scene, pk), tmp_path / "none.drum", poll_s=0.0)
    assert mon.feed("Step Time v_ke_per_grain CPULeft\n") is None
    assert mon.feed("100 0.0001 1e-9 3.2\n") is None
    msg = mon.feed("200 0.0002 -nan 3.1\n")
    assert msg == ("watch: step 200: all grains: thermo v_ke_per_grain = nan (not finite; the "
                   "engine's state holds NaN or inf)")
    assert mon.thermo_rows == 2


def test_monitor_checks_dump_frames(tmp_path: Path) -> None:
    scene = _pair_scene(gravity=0.0)
    pk = make_packing(scene)
    path = tmp_path / "dump.drum"
    cols = ["id", "type", "radius", "mass", "x", "y", "z", "vx", "vy"]
    with DumpWriter(path, cols) as dw:
        for step, vx in ((0, 0.0), (100, math.nan)):
            dw.write_frame(step, pk.box, {"id": pk.id, "type": pk.type, "radius": pk.radius,
                                          "mass": pk.mass, "x": pk.x, "y": pk.y, "z": pk.x * 0,
                                          "vx": np.array([0.0, vx]), "vy": pk.vy})
    mon = w.EngineMonitor(w.Watch(scene, pk), path, poll_s=0.0)
    msg = mon.feed("some output line\n")
    assert msg == "watch: step 100: grain 2: vx = nan (not finite)"
    assert mon.frames == 2
    # without omegaz in the dump, rotation is left out but the energy check still runs
    assert mon.describe("lost")["energy_checked"] is True


def test_monitor_of_a_resumed_run_skips_the_earlier_frames(tmp_path: Path) -> None:
    """A resumed run's monitor starts reading at the dump's size when the run starts: frames
    before it (checked by the runs that wrote them) are not parsed again, even a broken one,
    and the first frame it reads, the restart's state, starts the energy budget."""
    scene = _pair_scene(gravity=0.0)
    pk = make_packing(scene)
    path = tmp_path / "dump.drum"
    cols = ["id", "type", "radius", "mass", "x", "y", "z", "vx", "vy"]

    def frames(steps_vx, append):  # type: ignore[no-untyped-def]
        with DumpWriter(path, cols, append=append) as dw:
            for step, vx in steps_vx:
                dw.write_frame(step, pk.box, {"id": pk.id, "type": pk.type,
                                              "radius": pk.radius, "mass": pk.mass, "x": pk.x,
                                              "y": pk.y, "z": pk.x * 0,
                                              "vx": np.array([0.0, vx]), "vy": pk.vy})

    frames([(0, 0.0), (100, math.nan)], append=False)  # an earlier run's frames
    offset = path.stat().st_size
    frames([(200, 1e-3), (300, 1e-3)], append=True)  # this run's: moving, as at its restart
    mon = w.EngineMonitor(w.Watch(scene, pk), path, poll_s=0.0, rebase_on_first_frame=True,
                          start_offset=offset)
    assert mon.finish() is None  # the NaN frame before the offset is not read
    assert mon.frames == 2
    d = mon.describe("lost")
    assert d["energy_budget_from_step"] == 200
    assert d["dump_read_from_byte"] == offset
    # read from byte 0, the same dump fails at the earlier run's NaN
    assert w.EngineMonitor(w.Watch(scene, pk), path, poll_s=0.0).finish() == (
        "watch: step 100: grain 2: vx = nan (not finite)")


def test_rough_wall_pocket_is_inside_the_drum() -> None:
    """A grain resting in the pocket between two wall spheres spaced 4 r_w apart sits deeper
    than R_drum − R_i + 0.25 R_i (the smooth wall's limit), yet is inside the drum: the watch's
    limit is the pocket bottom (drumgen.model.rough_wall) plus its allowance."""
    from drumgen.model import rough_wall

    base = _pair_scene(wall="rough", gravity=0.0)  # the grains are moved by hand: no work
    scene = base.model_copy(update={"drum": base.drum.model_copy(
        update={"wall_sphere_spacing": 4 * base.drum.wall_sphere_radius})})
    pk = make_packing(scene)
    wall = ~pk.grain_mask
    phi = np.sort(np.arctan2(pk.y[wall], pk.x[wall]))
    mid = 0.5 * (phi[0] + phi[1])
    rho = float(rough_wall.pocket_radius(scene, R))
    assert rho > scene.drum.radius - R + 0.25 * R  # beyond the smooth wall's limit
    watch = w.Watch(scene, pk)
    x, y = pk.x.copy(), pk.y.copy()
    x[0], y[0] = rho * math.cos(mid), rho * math.sin(mid)
    x[1], y[1] = 0.0, 0.0
    assert watch.check(1, _state(pk, x=x, y=y)) is None
    # 0.3 R_i deeper than the pocket bottom (beyond the 0.25 R_i allowance): outside
    x[0], y[0] = (rho + 0.3 * R) * math.cos(mid), (rho + 0.3 * R) * math.sin(mid)
    msg = w.Watch(scene, pk).check(2, _state(pk, x=x, y=y))
    assert msg is not None
    assert "pocket bottom" in msg
    assert "grain 1" in msg


def test_rebase_starts_the_budget_at_a_resumed_state() -> None:
    """A run resumed from a restart file without its earlier frames: the watch takes the
    restart's state (a grain lifted by h, at rest) as the budget's start. Falling back by h it
    may then move at sqrt(2 g h) (+1 %), which the start state's budget (the grain never fell)
    does not allow; moving faster still fails."""
    scene = _pair_scene()
    pk = make_packing(scene)
    h = 1e-3
    lifted = pk.y.copy()
    lifted[0] += h
    v = math.sqrt(2 * 9.81 * h)
    fallen = _state(pk, vy=np.array([-v, 0.0]), omegaz=np.zeros(2))
    assert w.Watch(scene, pk).check(2, fallen) is not None  # no history: v out of nowhere
    watch = w.Watch(scene, pk)
    watch.rebase(1, _state(pk, y=lifted, vx=np.zeros(2), vy=np.zeros(2), omegaz=np.zeros(2)))
    assert watch.check(2, fallen) is None
    assert watch.describe("test")["energy_budget_from_step"] == 1
    faster = w.Watch(scene, pk)
    faster.rebase(1, _state(pk, y=lifted, vx=np.zeros(2), vy=np.zeros(2), omegaz=np.zeros(2)))
    assert faster.check(2, _state(pk, vy=np.array([-1.02 * v, 0.0]), omegaz=np.zeros(2)))
