"""The paper's law against each engine's law, term by term, measured on a real configuration.

Beside each deck's fidelity verdict (:mod:`drumgen.engines.contact`), ``drumgen compare`` reports
how
far the engine's law (with the deck's very coefficients: :mod:`drumgen.engines.reference`'s
translation) is from the scene's own law on the contacts of the start state with the tier-1
random velocities. Every contact is evaluated by both law functions of
:mod:`reference_impl.laws` with the same geometry and velocities (the wall at rest: the wall
velocity is a separate fidelity term). Per term X (normal elastic, normal damping, tangential
force, torque on i; the same at the wall):

- ``max_rel``: max over contacts |X_engine − X_paper| / max over contacts |X_paper|;
- ``median_rel``: median over contacts with X_paper ≠ 0 of |X_engine − X_paper| / |X_paper|.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from drumgen.crossval.runs import baseline_scene
from drumgen.engines.reference import scene_contact_law
from drumgen.model.packing import Packing
from drumgen.scene import Scene
from reference_impl import laws as L

TERMS = ("normal_elastic", "normal_damping", "tangential", "torque")


@dataclass(frozen=True)
class TermDifference:
    """One term: ``term`` (``wall_`` prefix at the wall), ``contacts``, ``max_rel``,
    ``median_rel``, ``paper_scale`` (max |X_paper|, N or N m)."""

    term: str
    contacts: int
    max_rel: float
    median_rel: float
    paper_scale: float

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _lookup(table: Any, ti: np.ndarray, tj: np.ndarray | None) -> Any:
    """Per-contact parameters from a table {(ti, tj): params} / {t: params} (or one object)."""
    from dataclasses import fields

    if not isinstance(table, dict):
        return table
    first = next(iter(table.values()))
    out = {}
    for f in fields(first):
        if f.name == "floor":
            continue
        arr = np.zeros(ti.size)
        for k in range(ti.size):
            if tj is None:
                p = table[int(ti[k])]
            else:
                p = table.get((int(ti[k]), int(tj[k])), table.get((int(tj[k]), int(ti[k]))))
            arr[k] = getattr(p, f.name)
        out[f.name] = arr
    return type(first)(**out, floor=first.floor)


def _terms(res: Any) -> dict[str, np.ndarray]:
    z = np.zeros_like(res.F_n)
    return {"normal_elastic": res.F_n_elastic, "normal_damping": res.F_n - res.F_n_elastic,
            "tangential": res.F_t if res.F_t is not None else z,
            "torque": res.torque_i if res.torque_i is not None else z}


def _diff(term: str, a: np.ndarray, b: np.ndarray) -> TermDifference:
    scale = float(np.max(np.abs(b))) if b.size else 0.0
    d = np.abs(a - b)
    nz = np.abs(b) > 0
    med = float(np.median(d[nz] / np.abs(b[nz]))) if nz.any() else (0.0 if not d.any()
                                                                      else np.inf)
    mx = float(d.max() / scale) if scale > 0 else (0.0 if not d.any() else np.inf)
    return TermDifference(term, int(a.size), mx, med, scale)


def law_differences(scene: Scene, engine: str, packing: Packing) -> list[TermDifference]:
    """The measured differences (module docstring) of ``engine``'s law from the scene's law on
    ``packing`` (its velocities as given), pairs and wall."""
    from scipy.spatial import cKDTree


    paper_grain, paper_wall, _ = scene_contact_law(scene, packing)
    eng_grain, eng_wall, _ = scene_contact_law(baseline_scene(scene, engine), packing)
    law_p = L.get_law(next(iter(paper_grain.values())) if isinstance(paper_grain, dict)
                      else paper_grain)
    first = next(iter(eng_grain.values())) if isinstance(eng_grain, dict) else eng_grain
    law_e = L.get_law(first)
    name_e = L.law_name(first)
    g = np.flatnonzero(packing.grain_mask)
    x = np.column_stack([packing.x[g], packing.y[g]])
    v = np.column_stack([packing.vx[g], packing.vy[g]])
    w = np.asarray(packing.omegaz[g], dtype=float)
    r = packing.radius[g]
    m = packing.mass[g]
    t = packing.type[g]
    out: list[TermDifference] = []
    pairs = cKDTree(x).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    if pairs.size:
        i, j = pairs[:, 0], pairs[:, 1]
        d = np.hypot(x[i, 0] - x[j, 0], x[i, 1] - x[j, 1])
        xi = r[i] + r[j] - d
        k = xi > 0
        i, j, d, xi = i[k], j[k], d[k], xi[k]
        if i.size:
            n = (x[i] - x[j]) / d[:, None]
            args = (xi, n, v[i] - v[j], w[i], w[j], r[i], r[j], L.effective_mass(m[i], m[j]))
            rp = law_p(*args, L.effective_radius(r[i], r[j]), _lookup(paper_grain, t[i], t[j]))
            re = law_e(*args, L.effective_radius(r[i], r[j]), _lookup(eng_grain, t[i], t[j]))
            tp, te = _terms(rp), _terms(re)
            out += [_diff(term, te[term], tp[term]) for term in TERMS]
    if scene.drum.wall == "smooth" and paper_wall is not None and eng_wall is not None:
        rd = scene.drum.radius
        dist = np.hypot(x[:, 0], x[:, 1])
        gap = rd - dist
        k = np.flatnonzero((gap < r) & (dist > 0))
        if k.size:
            n = -x[k] / dist[k, None]
            xi = r[k] - gap[k]
            r_w = -2.0 * rd
            args = (xi, n, v[k], w[k], None, r[k], r_w, m[k])
            rp = law_p(*args, r[k], _lookup(paper_wall, t[k], None), wall=True)
            re = law_e(*args, L.wall_effective_radius(name_e, r[k], r_w),
                       _lookup(eng_wall, t[k], None), wall=True)
            tp, te = _terms(rp), _terms(re)
            out += [_diff("wall_" + term, te[term], tp[term]) for term in TERMS]
    return out
