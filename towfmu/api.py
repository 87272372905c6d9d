"""The Python API of towfmu: one function per job, over plain data and result objects with named fields.

Every function that takes a scenario accepts a :class:`~towfmu.scenario.Scenario`, a path to a scenario
JSON file, or a dict in the scenario format; keyword ``overrides`` change single entries (see
:func:`load_scenario`). Units are the scenario's: nondimensional (lengths in ship lengths L, time in
T = L/U, angles in radians) for the thesis' scenarios; SI for an SI scenario (``"units": "SI"``, its
time series in SI; its Jacobian and eigenvalues nondimensional with the per-second values added, its
margins, sensitivities and studies' files in SI; see docs/real-units.md). The result objects hold the
model's nondimensional numbers; their ``format``/``to_json_dict`` present them in the scenario's
units (``scenario.user_units``). State order of every 8x8 matrix:
:data:`towfmu.names.STATE_ORDER` = (v2, r2, v1, r1, y2, y1, psi2, psi1).

Example::

    import towfmu

    result = towfmu.simulate("scenarios/unstable.json", stop_time=20)
    print(result.signals["y1"][-1])
    lin = towfmu.linearize("scenarios/unstable.json", method="analytic")
    print(lin.degree_of_stability)
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Callable, Optional, Union

from towfmu.errors import ScenarioError
from towfmu.interrupts import DEFAULT_STEP_TIMEOUT
from towfmu.names import KEEP_ROWS
from towfmu.scenario import Scenario, parse_scenario, read_scenario_json, scenario_to_dict

__all__ = [
    "ENGINE_NAMES",
    "LINEARIZE_METHODS",
    "ScenarioLike",
    "build_fmus",
    "clarke_coefficients",
    "design_autopilot",
    "export_ssp",
    "hopf_points",
    "limit_cycle",
    "linearize",
    "load_scenario",
    "load_study",
    "simulate",
    "stability_region",
    "stability_report",
    "sweep",
]

#: What a function accepts as a scenario.
ScenarioLike = Union[Scenario, str, os.PathLike, Mapping]
#: The engines :func:`simulate` runs a scenario in.
ENGINE_NAMES = ("master", "reference", "libcosim", "ecos")
#: How :func:`linearize` gets the 8x8 Jacobian.
LINEARIZE_METHODS = ("cosim", "analytic")

#: Override keyword -> the scenario section it belongs to.
_OVERRIDE_SECTIONS = {
    "stop_time": "simulation",
    "step_size": "simulation",
    "output_interval": "simulation",
    "master": "simulation",
    "tension": "towline",
    "length": "towline",
    "attachment_leading": "towline",
    "attachment_trailing": "towline",
    "time_constant": "controller",
    "gains": "controller",
    "rudder_limit": "controller",
    **{name: "initial" for name in ("y1", "y2", "psi1", "psi2", "v1", "v2", "r1", "r2")},
}


def clarke_coefficients(
    length: float, beam: float, draught: float, block_coefficient: float, gyration_radius: Optional[float] = None
) -> dict[str, float]:
    """A ship's prime coefficients m, Iz, Yv, Yr, Nv, Nr, Yvdot, Yrdot, Nvdot, Nrdot on its own length, from
    its main particulars [m] by Clarke, Gedling and Hine (1983) (``gyration_radius`` k [m], default 0.25
    length), ready for an SI scenario's ``coefficients``. Raises ParameterError for a particular that
    is not a positive number; outside the regressions' range it warns (``warnings.warn``)."""
    import warnings

    from towfmu.errors import ParameterError
    from towfmu.physics.clarke import Particulars, range_warnings
    from towfmu.physics.clarke import clarke_coefficients as _clarke

    k = 0.25 * length if gyration_radius is None else gyration_radius
    part = Particulars(length, beam, draught, block_coefficient, k)
    try:
        out = _clarke(part)
    except ValueError as exc:
        name, _, reason = str(exc).partition(": ")
        raise ParameterError(name, reason) from None
    for w in range_warnings(part):
        warnings.warn(w, stacklevel=2)
    return out


def load_scenario(source: ScenarioLike, **overrides: Any) -> Scenario:
    """A validated scenario from a Scenario, a JSON file path or a dict, with ``overrides`` applied.

    Parameters
    ----------
    source : Scenario, str, os.PathLike or Mapping
        The scenario (a path is read as JSON; a bare name such as ``"unstable"`` is the bundled
        scenario of that name, see :mod:`towfmu.scenario.bundled`).
    **overrides
        Single entries to change: ``stop_time``, ``step_size``, ``output_interval``, ``master``
        (simulation); ``tension``, ``length``, ``attachment_leading``, ``attachment_trailing``
        (towline); ``time_constant``, ``gains`` (a dict k_psi, k_v, k_r, k_y), ``rudder_limit``
        (controller); an initial state by name (``y1=0.05``). ``time_constant`` replaces given gains
        and vice versa.

    Returns
    -------
    Scenario
        Validated; ``scenario.source`` is its normalised dict.

    Raises
    ------
    ScenarioError
        Naming the field and the reason, for invalid input or an unknown override.
    """
    if isinstance(source, Scenario):
        if not overrides:
            return source
        data: Any = scenario_to_dict(source)
        origin = source.name
    elif isinstance(source, (str, os.PathLike)):
        from towfmu.scenario import load_scenario as _load
        from towfmu.scenario import resolve_scenario_path

        path = resolve_scenario_path(source)  # a bare name ("unstable"): the bundled scenario
        if not overrides:
            return _load(path)
        data, origin = read_scenario_json(path), str(path)
    elif isinstance(source, Mapping):
        data, origin = dict(source), "<dict>"
    else:
        raise ScenarioError("scenario", f"expected a Scenario, a path or a dict, got {type(source).__name__}")
    if not isinstance(data, Mapping):
        raise ScenarioError("scenario", "expected a JSON object")
    data = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in data.items()}
    for key, value in overrides.items():
        section = _OVERRIDE_SECTIONS.get(key)
        if section is None:
            raise ScenarioError(key, f"unknown override; known: {', '.join(_OVERRIDE_SECTIONS)}")
        block = data.setdefault(section, {})
        if not isinstance(block, dict):
            raise ScenarioError(section, "must be an object")
        if key == "time_constant":
            block.pop("gains", None)
        elif key == "gains":
            block.pop("time_constant", None)
        block[key] = value
    return parse_scenario(data, origin=origin)


def simulate(
    scenario: ScenarioLike,
    engine: str = "master",
    *,
    fmu_dir: Optional[Union[str, Path]] = None,
    progress: Optional[Callable[[float, float], None]] = None,
    keep: Optional[int] = KEEP_ROWS,
    step_timeout: Optional[float] = DEFAULT_STEP_TIMEOUT,
    **overrides: Any,
):
    """Run a scenario in one engine and return its time series.

    Parameters
    ----------
    scenario : ScenarioLike
    engine : {"master", "reference", "libcosim", "ecos"}
        ``master``: towfmu's co-simulation master on fmpy (the scenario's ``simulation.master``
        algorithm); ``reference``: the monolithic ``solve_ivp`` solution of the same equations (DOP853,
        rtol 1e-11); ``libcosim`` / ``ecos``: the scenario's SSP package in those engines (Jacobi,
        extras ``engines``).
    fmu_dir : path, optional
        Where the built FMUs are (default: :func:`towfmu.fmu.catalog.default_fmu_dir`).
    progress : callable(t_done, t_stop), optional
        Called by the master as the run goes.
    keep : int or None
        The master: the most output rows the result keeps in memory (default
        :data:`towfmu.names.KEEP_ROWS`, 20,000, as the command line; a longer run's rows are
        thinned evenly, the first and the last kept; ``result.extras["rows"]`` counts them all).
        None keeps every row (about 96 bytes a row).
    step_timeout : float or None
        The master: the longest one macro step may take [s] (default 60, as ``towfmu run
        --step-timeout``; None or 0: no limit); a longer step stops the run as an FMU failure
        (``completed`` False, ``message`` naming the FMU and the time, the rows so far kept).
    **overrides
        As :func:`load_scenario` (``stop_time=20``, ``master="gauss-seidel"``, ...).

    Returns
    -------
    SimulationResult
        ``time`` (n,) [T]; ``signals``: dict of (n,) arrays keyed by :data:`towfmu.names.SIGNAL_NAMES`
        (angles in rad); ``completed`` (False if the run had to stop), ``message``,
        ``stop_time_reached``, ``wall_time`` [s].
    """
    sc = load_scenario(scenario, **overrides)
    if engine == "master":
        from towfmu.engines.master import simulate_scenario

        if keep is not None and (isinstance(keep, bool) or int(keep) != keep or keep < 4):
            raise ScenarioError("keep", f"must be a whole number >= 4 or None, got {keep!r}")
        return simulate_scenario(sc, fmu_dir=_path(fmu_dir), progress=progress, max_rows=keep,
                                 step_timeout=step_timeout or None)  # fmt: skip
    if engine == "reference":
        from towfmu.engines.reference import solve_reference

        return solve_reference(sc)  # a pair's PairOde, a chain's ChainOde
    if engine in ("libcosim", "ecos"):
        from towfmu.engines.common import run_engine
        from towfmu.ssp import scenario_ssp_bytes

        sim = sc.simulation
        with tempfile.TemporaryDirectory(prefix="towfmu-") as tmp:
            path = Path(tmp) / f"{sc.name}.ssp"
            path.write_bytes(scenario_ssp_bytes(sc, _path(fmu_dir)))
            return run_engine(engine, path, sim.stop_time, sim.step_size, sim.output_every)
    raise ScenarioError("engine", f"unknown engine {engine!r}; known: {', '.join(ENGINE_NAMES)}")


def linearize(scenario: ScenarioLike, method: str = "cosim", *, fmu_dir: Optional[Union[str, Path]] = None,
              **overrides: Any):  # fmt: skip
    """The 8x8 Jacobian of the coupled pair at straight-line towing, and its eigen-analysis.

    Parameters
    ----------
    scenario : ScenarioLike
    method : {"cosim", "analytic"}
        ``cosim``: perturb the coupled FMUs (the extractor: step map of the second-order master,
        Richardson-extrapolated; error estimate reported); ``analytic``: the thesis' closed form
        (Appendix H), written independently of the FMUs on purpose.
    fmu_dir : path, optional
    **overrides
        As :func:`load_scenario`.

    Returns
    -------
    LinearModel
        ``jacobian`` (8, 8) [1/T] in ``state_order``; ``analysis`` (eigenvalues, modes, verdict);
        ``eigenvalues`` (8,); ``degree_of_stability`` [1/T] (largest real part; > 0 unstable);
        ``stable``; ``error_estimate`` (0 for the closed form); ``warnings``.
    """
    sc = load_scenario(scenario, **overrides)
    if method == "cosim":
        from towfmu.linear.extract import linearize_scenario

        return linearize_scenario(sc, _path(fmu_dir))
    if method == "analytic":
        from towfmu.linear.eigen import eigen_analysis
        from towfmu.linear.extract import LinearModel

        if sc.is_chain:  # the 4N x 4N closed form, in the chain's state order
            from towfmu.linear.chain_stability import chain_analytic_jacobian
            from towfmu.names import chain_state_order

            A, order = chain_analytic_jacobian(sc), chain_state_order(sc.n_ships)
            return LinearModel(A, eigen_analysis(A, order), "analytic", {}, 0.0, 0.0, 0.0, state_order=order)
        from towfmu.linear.stability import analytic_jacobian

        A = analytic_jacobian(sc)
        return LinearModel(A, eigen_analysis(A), "analytic", {}, 0.0, 0.0, 0.0)
    raise ScenarioError("method", f"unknown method {method!r}; known: {', '.join(LINEARIZE_METHODS)}")


def stability_report(scenario: ScenarioLike, method: str = "both", *, fmu_dir: Optional[Union[str, Path]] = None,
                     margins: bool = True, **overrides: Any):  # fmt: skip
    """The stability verdict that ``towfmu run`` prints: the coupled 8x8 by ``method`` ("cosim",
    "analytic" or "both", which also reports their largest difference), its eigen-analysis and the
    classical criteria (the trailing ship alone); with ``margins`` (default) also the margins
    (:mod:`towfmu.nonlinear.margins`: critical TC, T, l, xp1, xp2, least-damped mode, nearest Hopf
    point, a sentence) and the sensitivities (:mod:`towfmu.studies.sensitivity`). Returns a
    :class:`~towfmu.linear.stability.StabilityReport` (``format()`` gives the text,
    ``to_json_dict()`` what ``linear.json`` holds)."""
    from towfmu.linear.stability import stability_report as _report

    sc = load_scenario(scenario, **overrides)
    if sc.is_chain:  # a ChainStabilityReport; the margins are a pair's only for now (its text says so)
        from towfmu.linear.chain_stability import chain_stability_report

        return chain_stability_report(sc, method, fmu_dir=_path(fmu_dir))
    report = _report(sc, method, fmu_dir=_path(fmu_dir))
    if margins:
        from towfmu.nonlinear.margins import attach_margins

        attach_margins(report, sc)
    return report


def load_study(spec: Any, kind: Optional[str] = None):
    """A validated study spec from a spec object, a JSON file path or a dict (``kind``: require
    "sweep" or "region"). A dict's ``base`` may be a Scenario, a path or a scenario dict."""
    from towfmu.studies.spec import RegionSpec, SweepSpec, load_spec, parse_spec

    if isinstance(spec, (SweepSpec, RegionSpec)):
        return spec
    if isinstance(spec, (str, os.PathLike)):
        return load_spec(spec, kind=kind)
    if isinstance(spec, Mapping):
        return parse_spec(dict(spec), origin="<dict>", kind=kind, base_dir=Path.cwd())
    raise ScenarioError("spec", f"expected a study spec, a path or a dict, got {type(spec).__name__}")


def sweep(spec: Any, *, method: Optional[str] = None, workers: Optional[int] = None,
          fmu_dir: Optional[Union[str, Path]] = None):  # fmt: skip
    """The degree of stability against one parameter (a sweep spec: object, path or dict).

    ``method`` "analytic" (closed form, batched; default) or "cosim" (the extractor at each point);
    ``workers``: local processes (default: inline for one task, else a process pool). Returns a
    :class:`~towfmu.studies.sweep.SweepResult` (``values`` (n, k) of the varied and series
    parameters, ``degree`` (n,) [1/T], ``crossings``)."""
    from towfmu.studies.executors import make_executor
    from towfmu.studies.sweep import run_sweep

    s = load_study(spec, kind="sweep")
    executor = None if workers is None else make_executor(workers=workers, progress=False)
    try:
        return run_sweep(s, method=method, executor=executor, fmu_dir=fmu_dir)
    finally:
        if executor is not None:
            executor.close()


def stability_region(spec: Any, *, method: Optional[str] = None, root: Optional[str] = None,
                     workers: Optional[int] = None, fmu_dir: Optional[Union[str, Path]] = None):  # fmt: skip
    """Where the degree of stability changes sign: a region spec (object, path or dict), e.g. the
    critical TC against towline length per tension (thesis Figure 14).

    Returns a :class:`~towfmu.studies.region.RegionResult`: ``value`` (c,) the crossings of the
    scanned parameter, ``direction`` (c,) +1 stable->unstable / -1, ``frequency`` (c,) of the critical
    eigenvalue, ``point`` (c,) the outer point of each, ``degree`` (k, ny) the scanned map."""
    from towfmu.studies.executors import make_executor
    from towfmu.studies.region import find_region

    s = load_study(spec, kind="region")
    executor = None if workers is None else make_executor(workers=workers, progress=False)
    try:
        return find_region(s, method=method, root=root, executor=executor, fmu_dir=fmu_dir)
    finally:
        if executor is not None:
            executor.close()


def design_autopilot(spec: Any, *, write_to: Optional[Union[str, Path]] = None):
    """The leading ship's four gains that minimise the worst degree of stability over an envelope
    (tension, length, attachment points, speed, coefficient uncertainty) within a rudder-effort
    limit: a design spec (a :class:`~towfmu.studies.design_spec.DesignSpec`, a path or a dict; see
    docs/autopilot-design.md). ``write_to``: also write design.json and the margin maps there.

    Returns a :class:`~towfmu.studies.design.DesignResult`: ``gains`` (k_psi, k_v, k_r, k_y),
    ``worst_degree_of_stability``, ``worst_at``, ``effort`` (peak rudder angle [rad]),
    ``effort_limit``, ``degrees`` (every plant), ``pole_placement`` and ``best_pole_placement``
    (the references), ``controller()`` (the block a scenario accepts)."""
    from towfmu.studies.design import design_autopilot as _design
    from towfmu.studies.design_spec import DesignSpec, load_design_spec, parse_design_spec

    if isinstance(spec, DesignSpec):
        s = spec
    elif isinstance(spec, Mapping):
        s = parse_design_spec(spec)
    else:
        s = load_design_spec(spec)
    result = _design(s)
    if write_to is not None:
        from towfmu.studies.design_output import write_design

        write_design(result, write_to)
    return result


def limit_cycle(scenario: ScenarioLike, **options: Any):
    """How the motion of a scenario ends: decays, a limit cycle (amplitudes, period, rudder
    saturation), grows or diverges, from a long co-simulation extended until the envelope settles.
    ``options``: see :func:`towfmu.nonlinear.cycle.limit_cycle` (``step_size``, ``max_time``,
    ``engine`` "cosim"/"reference", ``fmu_dir``, ...). Returns a
    :class:`~towfmu.nonlinear.cycle.LimitCycleResult`."""
    from towfmu.nonlinear.cycle import limit_cycle as _limit_cycle

    return _limit_cycle(load_scenario(scenario), **options)


def hopf_points(scenario: ScenarioLike, tc_range: tuple[float, float] = (0.05, 20.0), n: int = 160):
    """Every critical control time constant TC in ``tc_range`` of the scenario's tow, each with the
    first Lyapunov coefficient of its Hopf bifurcation (``l1 < 0`` supercritical, ``> 0`` subcritical)
    and the normal form's cycle amplitude. Returns a list of
    :class:`~towfmu.nonlinear.normal_form.HopfPoint`."""
    from towfmu.nonlinear.normal_form import hopf_points as _hopf_points

    return _hopf_points(load_scenario(scenario), tc_range, n)


def build_fmus(out_dir: Optional[Union[str, Path]] = None, *, names: Optional[Sequence[str]] = None,
               force: bool = False):  # fmt: skip
    """Build the four FMUs (or ``names``) into ``out_dir`` (default
    :func:`towfmu.fmu.catalog.default_fmu_dir`); FMUs whose sources did not change are skipped.
    Returns a list of :class:`~towfmu.fmu.build.BuildOutcome` (identifier, path, built)."""
    from towfmu.fmu.build import build_all
    from towfmu.fmu.catalog import FMUS

    return build_all(_path(out_dir), tuple(names) if names else tuple(FMUS), force=force)


def export_ssp(scenario: ScenarioLike, path: Union[str, Path], *, fmu_dir: Optional[Union[str, Path]] = None,
               **overrides: Any) -> Path:  # fmt: skip
    """Write the scenario's towing pair as an SSP 1.0 package (the four FMUs, the connections, the
    parameter set, the experiment) for other FMI/SSP tools; returns the path written."""
    from towfmu.ssp import scenario_ssp_bytes

    sc = load_scenario(scenario, **overrides)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(scenario_ssp_bytes(sc, _path(fmu_dir)))
    return out


def _path(p: Optional[Union[str, Path]]) -> Optional[Path]:
    return None if p is None else Path(p)
