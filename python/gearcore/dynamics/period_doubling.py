"""The period-doubled branch: branch switching at a Floquet multiplier -1 and its continuation by
shooting over two forcing periods.

The forcing period is the mesh period for a model forced at mesh orders only and one pinion
revolution otherwise (:func:`gearcore.dynamics.flow_map.is_revolution_forced`). The period-one
orbits are fixed points of the forcing-period map P; where a multiplier of P crosses -1 (eigenvector
e) a branch of period-two orbits, fixed points of P o P, bifurcates. On the map over two forcing
periods (its shooting segments cut at whole mesh periods in each) the period-one orbit is the
point Y* = (y*, y*) and the new branch leaves it along (e, -e) with no first-order change of the
parameter: the branch is switched onto by one bordered correction on the hyperplane (e, -e) . (Y - Y*) = h,
then continued by the pseudo-arclength march of :mod:`gearcore.dynamics.continuation`.
"""
from __future__ import annotations

from concurrent.futures import Executor
from typing import Any

import numpy as np
import xarray as xr

from ..model import Model
from .continuation import _Branch, _march, _parameter_range, _progress, branch_dataset, static_deflection
from .flow_map import FlowMap, check_parameter, is_revolution_forced, segment_boundaries
from .periodic_orbit import ShootingError, initial_states, newton, orbit_at
from ..simulate import simulate


class PeriodMap(FlowMap):
    """The flow map over ``periods`` forcing periods (a count), each cut into ``segments`` shooting
    segments (a count) at whole mesh periods (a mesh-forced model: one segment per mesh period, at
    most); ``rpm`` (rev/min), ``torque`` (N m) and ``options`` as for :class:`FlowMap`."""

    def __init__(self, model: Model, rpm: float, torque: float, param: str = "rpm", *, periods: int = 1,
                 segments: int = 1, **options: Any):
        super().__init__(model, rpm, torque, param, segments=1, **options)
        z1 = int(model["gear.teeth"][0])
        self.forcing_mesh_periods = z1 if is_revolution_forced(model) else 1
        one = segment_boundaries(self.forcing_mesh_periods, min(int(segments), self.forcing_mesh_periods)) \
            if self.forcing_mesh_periods > 1 else np.array([0, 1])
        if isinstance(periods, bool) or not isinstance(periods, int) or periods < 1:
            raise ValueError(f"periods: expected an integer >= 1 (forcing periods), got {periods!r}")
        self.periods = periods
        self.boundaries = np.concatenate([one[:-1] + k * self.forcing_mesh_periods for k in range(periods)]
                                         + [[periods * self.forcing_mesh_periods]]).astype(int)
        self.segments = self.boundaries.size - 1

    def start_mesh_period(self, i: int) -> int:
        """Segment i starts at its mesh period within the revolution (the excitation repeats once
        per revolution)."""
        return int(self.boundaries[i]) % int(self.model["gear.teeth"][0])


def period_doubled_branch(model: Model, rpm: Any, torque: Any, pd_rpm: float, guess: Any, *, param: str = "rpm",
                          bounds: Any = None, h: float = 0.05, ds: float = 0.02,
                          ds_min: float = 1e-4, ds_max: float = 0.05, max_points: int = 200, tol: float = 1e-9,
                          rtol: float = 1e-11, atol: float = 1e-13, segments: int = 1, samples_per_mesh: int = 32,
                          fd_step: float = 1e-4, max_corrector_iterations: int = 6, workers: int | None = None,
                          executor: Executor | None = None, progress: bool | None = None) -> xr.Dataset:
    """The branch of period-two orbits born at the period doubling at ``pd_rpm`` (the value of
    ``param``: rev/min for "rpm", N m for "torque") over the range given as for :func:`continuation`
    (``rpm=(lo, hi)`` at fixed ``torque`` N m, etc.).

    ``guess``: the period-one orbit's state (x, dx/dtau; dimensionless) at the forcing-period
    marker near ``pd_rpm`` (e.g. ``branch["state"]`` at the period-doubling point of
    :func:`continuation`). The period-one orbit and its multiplier nearest -1 are recomputed at
    ``pd_rpm`` on the forcing-period map (``segments`` shooting segments per forcing period), the
    branch switched onto along (e, -e) with the offset ``h`` (scaled units, as the steps) and
    continued away from the period-one orbit (to the side of ``pd_rpm`` where the branch exists).
    Steps and tolerances as for :func:`continuation`: ``h``, ``ds``, ``ds_min``, ``ds_max`` are
    dimensionless arclengths in the scaled unknowns; ``max_points``: the number of points at most;
    ``tol``: the Newton tolerance on the continuity residual (dimensionless state); ``rtol``: CVODE's relative tolerance (dimensionless); ``atol``: its absolute tolerance on the state (dimensionless); ``samples_per_mesh``: the recorded samples per mesh period; ``fd_step``: the finite-difference step relative to the state range (dimensionless); ``max_corrector_iterations``: the number of corrector iterations per step at most.

    Returns the Dataset of :func:`continuation` for the orbits over two forcing periods (its
    ``segment_states`` has both periods' segments; ``state`` is the first), with
    ``attrs["forcing_periods"] = 2``, ``attrs["forcing_mesh_periods"]`` and
    ``attrs["period_doubling_value"]``, the located value.
    """
    check_parameter(model, param)
    lo, hi, rpm0, torque0 = _parameter_range(param, rpm, torque, bounds)
    opts = dict(samples_per_mesh=samples_per_mesh, rtol=rtol, atol=atol, fd_step=fd_step, workers=workers)
    with PeriodMap(model, rpm0, torque0, param, periods=1, segments=segments, executor=executor, **opts) as one:
        sol = newton(one, pd_rpm, initial_states(one, pd_rpm, guess), tol, 12)
        orbit = orbit_at(one, pd_rpm, sol, with_param=False)
        mu, vecs = np.linalg.eig(orbit.monodromy)
        k = int(np.argmin(np.abs(mu + 1.0)))
        if abs(mu[k] + 1.0) > 0.5 or abs(mu[k].imag) > 1e-9:
            raise ShootingError(f"period_doubled_branch: no multiplier near -1 at {param} = {pd_rpm:g} "
                                f"(multipliers {np.round(mu, 4).tolist()})")
        e = np.real(vecs[:, k])
        # the eigenvector at every segment start of the first period, propagated by the segment Jacobians
        e_seg = [e]
        for jac in orbit.segment_jacobians[:-1]:
            e_seg.append(jac @ e_seg[-1])
        e_seg = np.array(e_seg)
        y_scale = static_deflection(one.point(pd_rpm)[0], sol.values[0].response)
        size = orbit.state.size
        pool = one.pool
        with PeriodMap(model, rpm0, torque0, param, periods=2, segments=segments, executor=pool, **opts) as two:
            two.size = size
            states = np.concatenate([orbit.segment_states, orbit.segment_states])
            br = _Branch(two, lo, hi, tol, max_corrector_iterations, y_scale)
            switch = np.append(np.concatenate([e_seg, -e_seg]).reshape(-1), 0.0)
            switch /= np.linalg.norm(switch)
            u_pd = np.append(states.reshape(-1) / br.w, pd_rpm / br.p_scale)
            # the Jacobian at the offset point, not at the bifurcation: there the trivial branch's
            # tangent and (e, -e) both span its null space and the bordered system is singular
            offset = br.unscale(u_pd + h * switch)[0]
            jac = br.extended_jacobian(offset, pd_rpm, two.evaluate(offset, pd_rpm))
            first = br.correct(u_pd + h * switch, switch, jac)
            first.label = "period_doubling"
            points = [first]
            bar = _progress(progress, param, lo, hi)
            try:
                reason = _march(br, points, ds, ds_min, ds_max, max_points, 20.0, False, 0, bar)
            finally:
                bar.close()
    ds_out = branch_dataset(model, points, param, lo, hi, reason,
                            dict(y_scale=y_scale, shooting_segments=two.segments, rtol=rtol, atol=atol, tol=tol,
                                 fd_step=fd_step, samples_per_mesh=samples_per_mesh))
    ds_out.attrs.update({"forcing_periods": 2, "forcing_mesh_periods": one.forcing_mesh_periods,
                         "period_doubling_value": float(pd_rpm),
                         "map": f"two forcing periods ({2 * one.forcing_mesh_periods} mesh periods)"})
    return ds_out


def period_one_branch(model: Model, rpm: Any, torque: Any, *, param: str = "rpm", bounds: Any = None,
                      guess: Any = None, direction: str = "down", ds: float = 0.02, ds_min: float = 1e-4,
                      ds_max: float = 0.05, max_points: int = 200, tol: float = 1e-9, rtol: float = 1e-11,
                      atol: float = 1e-13, segments: int = 1, samples_per_mesh: int = 32, fd_step: float = 1e-4,
                      locate_iterations: int = 8, workers: int | None = None, executor: Executor | None = None,
                      progress: bool | None = None) -> xr.Dataset:
    """The period-one branch on the forcing-period map (one mesh period for a mesh-forced model)
    with its bifurcations located, as :func:`continuation` gives on the revolution map; arguments
    as there (``segments``: the number of shooting segments per forcing period). ``ds``, ``ds_min``,
    ``ds_max``: dimensionless arclengths in the scaled unknowns; ``max_points``: the number of
    points at most; ``tol``: the Newton tolerance on the continuity residual (dimensionless state); ``rtol``: CVODE's relative tolerance (dimensionless); ``atol``: its absolute tolerance on the state (dimensionless); ``samples_per_mesh``: the recorded samples per mesh period; ``fd_step``: the finite-difference step relative to the state range (dimensionless); ``locate_iterations``: the number of iterations that close in on
    each bifurcation."""
    check_parameter(model, param)
    lo, hi, rpm0, torque0 = _parameter_range(param, rpm, torque, bounds)
    p0 = lo if direction == "up" else hi
    with PeriodMap(model, rpm0, torque0, param, periods=1, segments=segments, samples_per_mesh=samples_per_mesh,
                   rtol=rtol, atol=atol, fd_step=fd_step, workers=workers, executor=executor) as one:
        sol = newton(one, p0, initial_states(one, p0, guess), tol, 12)
        y_scale = static_deflection(one.point(p0)[0], sol.values[0].response)
        br = _Branch(one, lo, hi, tol, 6, y_scale)
        e_p = np.append(np.zeros(br.n), 1.0 if direction == "up" else -1.0)
        points = [br.point(orbit_at(one, p0, sol), sol.iterations, e_p)]
        bar = _progress(progress, param, lo, hi)
        try:
            reason = _march(br, points, ds, ds_min, ds_max, max_points, 20.0, True, locate_iterations, bar)
        finally:
            bar.close()
    out = branch_dataset(model, points, param, lo, hi, reason,
                         dict(y_scale=y_scale, shooting_segments=one.segments, rtol=rtol, atol=atol, tol=tol,
                              fd_step=fd_step, samples_per_mesh=samples_per_mesh))
    out.attrs.update({"forcing_periods": 1, "forcing_mesh_periods": one.forcing_mesh_periods})
    return out


def check_by_simulation(model: Model, branch: xr.Dataset, index: int, rtol: float = 1e-11,
                        atol: float = 1e-13) -> tuple[float, float]:
    """``simulate`` from the branch's state at point ``index`` (an index) over its whole period (the
    forcing periods of ``attrs["forcing_periods"]``) with CVODE tolerances ``rtol``/``atol``
    (dimensionless): (|DF - branch DF| / DF, max|final state - start state|), dimensionless."""
    rpm, torque = float(branch["rpm"].values[index]), float(branch["torque"].values[index])
    mesh_periods = int(branch.attrs["forcing_periods"]) * int(branch.attrs["forcing_mesh_periods"])
    y0 = branch["state"].values[index]
    r = simulate(model, rpm, torque, initial_state=[float(v) for v in y0], record_from_initial_state=True,
                 max_extra_revolutions=0, record_mesh_periods=mesh_periods, rtol=rtol, atol=atol,
                 samples_per_mesh=int(branch.attrs.get("samples_per_mesh", 32)))
    df = float(branch["df"].values[index])
    return abs(float(r.df) - df) / df, float(np.max(np.abs(np.asarray(r.final_state) - y0)))
