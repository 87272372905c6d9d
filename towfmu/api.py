"""The Python API of towfmu: one function per job, over plain data and result objects with named fields.

Every function that takes a scenario accepts a :class:`~towfmu.scenario.Scenario`, a path to a scenario
JSON file, a bundled scenario's name (``"unstable"``) or a dict in the scenario format; keyword
``overrides`` change single entries (see :func:`load_scenario`). Every function that takes a study spec
accepts a spec object, a path, a bundled spec's name (``"appendix_l"``, ``"unstable_tc12"``) or a
dict, whose ``base`` may itself be a bundled scenario's name.

Units: nondimensional (lengths in ship lengths L, time in T = L/U, angles in radians) for the thesis'
scenarios; SI for an SI scenario (``"units": "SI"``; see docs/real-units.md). A simulation's time
series are in the scenario's units; every other result holds the model's nondimensional numbers and
presents them in the scenario's units through ``to_json_dict()``, ``to_pandas()`` and ``format()``;
each result's ``units`` names the unit of each field (:mod:`towfmu.presentation.result_view`).

State orders: :data:`towfmu.names.STATE_NAMES` (y1, y2, psi1, ...) for time series and initial
conditions, :data:`towfmu.names.STATE_ORDER` (v2, r2, v1, ...) for every 8x8 matrix; see
:mod:`towfmu.names`, the one statement of both (and of a chain's order).

Subscript 1 is the leading (towing) ship, 2 the trailing one.

Examples
--------
>>> import towfmu
>>> run = towfmu.simulate("unstable", stop_time=1)
>>> float(run["time"][-1]), run.units["y1"]
(1.0, 'L')
>>> lin = towfmu.linearize("unstable", method="analytic")
>>> lin.stable
False
"""

from __future__ import annotations

import difflib
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Optional, TypeVar, Union

from towfmu.errors import ScenarioError
from towfmu.interrupts import DEFAULT_STEP_TIMEOUT
from towfmu.names import GAIN_NAMES, KEEP_ROWS, STATE_NAMES
from towfmu.scenario import Scenario, parse_scenario, read_scenario_json, scenario_to_dict

if TYPE_CHECKING:
    from towfmu.fmu.build import BuildOutcome
    from towfmu.linear.chain_stability import ChainStabilityReport
    from towfmu.linear.extract import Linearizer, LinearModel
    from towfmu.linear.stability import StabilityReport
    from towfmu.master.execution import Execution, SimulationResult
    from towfmu.nonlinear.cycle import LimitCycleResult
    from towfmu.nonlinear.normal_form import HopfPoints
    from towfmu.studies.design import DesignResult
    from towfmu.studies.design_spec import DesignSpec
    from towfmu.studies.executors import Executor
    from towfmu.studies.region import RegionResult
    from towfmu.studies.spec import RegionSpec, SweepSpec
    from towfmu.studies.sweep import SweepResult
    from towfmu.studies.uncertainty import UncertaintyResult
    from towfmu.studies.uncertainty_spec import UncertaintySpec

__all__ = [
    "ENGINE_NAMES",
    "LINEARIZE_METHODS",
    "LOOPS",
    "PathLike",
    "Progress",
    "ScenarioLike",
    "Session",
    "SpecLike",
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
    "uncertainty",
]

#: What a function accepts as a scenario: a Scenario, a path or bundled name, or a scenario dict.
ScenarioLike = Union[Scenario, str, "os.PathLike[str]", Mapping[str, Any]]
#: What a function accepts as a study spec: a spec object, a path or bundled name, or a dict.
SpecLike = Union["SweepSpec", "RegionSpec", "DesignSpec", str, "os.PathLike[str]", Mapping[str, Any]]
#: A file or folder.
PathLike = Union[str, "os.PathLike[str]"]
#: ``progress=``: True (a tqdm bar on stderr), False (nothing) or a callable ``fn(done, total)``.
Progress = Union[bool, Callable[[float, float], object]]
_T = TypeVar("_T")
#: The engines :func:`simulate` runs a scenario in.
ENGINE_NAMES = ("master", "reference", "libcosim", "ecos")
#: How :func:`linearize` gets the 8x8 Jacobian.
LINEARIZE_METHODS = ("cosim", "analytic")
#: What :func:`linearize` returns: the autopilot's loop closed, or open with the rudder as the input.
LOOPS = ("closed", "open")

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
    **{name: "initial" for name in STATE_NAMES},
}
#: The overrides an analysis at straight-line towing uses (the others would be ignored: refused).
_LINEAR_OVERRIDES = ("tension", "length", "attachment_leading", "attachment_trailing", "time_constant", "gains")


def _did_you_mean(name: str, known: Sequence[str]) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f"did you mean {close[0]!r}? " if close else ""


def _check_overrides(overrides: Mapping[str, Any], allowed: Sequence[str], what: str) -> None:
    """Refuse an override ``what`` would ignore (naming what it takes)."""
    for key in overrides:
        if key not in _OVERRIDE_SECTIONS:
            continue  # load_scenario reports it, with a suggestion
        if key not in allowed:
            raise ScenarioError(key, f"{what} would ignore this override; it takes {', '.join(allowed)}")


def _check_workers(workers: Optional[int]) -> None:
    if workers is None:
        return
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ScenarioError("workers", f"must be a whole number >= 1 or None (one per core), got {workers!r}")


def _path(p: Optional[PathLike]) -> Optional[Path]:
    return None if p is None else Path(p)


def _progress_callback(progress: Progress, desc: str) -> tuple[Optional[Callable[[float, float], None]], Any]:
    """(callback for the master's ``progress(t_done, t_stop)``, a bar to close or None)."""
    if progress is False or progress is None:
        return None, None
    if progress is True:
        from tqdm import tqdm

        bar = tqdm(total=1.0, desc=desc, unit="run", leave=False, bar_format="{l_bar}{bar}| {elapsed}")

        def update(done: float, total: float) -> None:
            bar.n = min(done / total, 1.0) if total else 1.0
            bar.refresh()

        return update, bar
    if callable(progress):
        fn = progress

        def call(done: float, total: float) -> None:
            fn(done, total)

        return call, None
    raise ScenarioError("progress", f"must be True, False or a callable fn(done, total), got {progress!r}")


def _staged(progress: Progress, desc: str, fn: Callable[[], _T], total: float = 1.0) -> _T:
    """``fn()`` with ``progress`` told at its start (0, total) and its end (total, total)."""
    callback, bar = _progress_callback(progress, desc)
    try:
        if callback is not None:
            callback(0.0, total)
        out = fn()
        if callback is not None:
            callback(total, total)
        return out
    finally:
        if bar is not None:
            bar.close()


def _executor_progress(progress: Progress) -> Any:
    """The executors' ``progress``: "always" (a bar in a notebook too) for True."""
    if progress is True:
        return "always"
    if progress is False or progress is None:
        return False
    if callable(progress):
        return progress
    raise ScenarioError("progress", f"must be True, False or a callable fn(done, total), got {progress!r}")


def _executor(workers: Optional[int], progress: Progress) -> Optional[Executor]:
    """A local executor for ``workers`` (None: one process per core) with ``progress``, or None for
    the study's default (no workers, no progress)."""
    _check_workers(workers)
    if workers is None and progress is False:
        return None
    from towfmu.studies.executors import make_executor

    return make_executor(workers=workers, progress=_executor_progress(progress))


def clarke_coefficients(
    length: float, beam: float, draught: float, block_coefficient: float, gyration_radius: Optional[float] = None
) -> dict[str, float]:
    """A ship's prime coefficients from its main particulars (Clarke, Gedling and Hine 1983).

    Parameters
    ----------
    length, beam, draught : float
        Length between perpendiculars, beam and draught [m].
    block_coefficient : float
        C_B [-].
    gyration_radius : float, optional
        Yaw radius of gyration k [m] (default 0.25 ``length``).

    Returns
    -------
    dict of str to float
        m, Iz, Yv, Yr, Nv, Nr, Yvdot, Yrdot, Nvdot, Nrdot, prime on the ship's own length, ready for
        an SI scenario's ``coefficients``.

    Raises
    ------
    ParameterError
        For a particular that is not a positive number. Outside the regressions' range it warns
        (``warnings.warn``).

    Examples
    --------
    >>> c = towfmu.clarke_coefficients(150.0, 25.0, 8.0, 0.7)
    >>> sorted(c)[:3], c["Yv"] < 0
    (['Iz', 'Nr', 'Nrdot'], True)
    """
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
    """A validated scenario from a Scenario, a JSON file path, a bundled name or a dict, with
    ``overrides`` applied.

    Parameters
    ----------
    source : Scenario, str, os.PathLike or Mapping
        The scenario (a path is read as JSON; a bare name such as ``"unstable"`` is the bundled
        scenario of that name, see :mod:`towfmu.scenario.bundled`).
    **overrides
        Single entries to change, in the scenario's units: ``stop_time``, ``step_size``,
        ``output_interval``, ``master`` (simulation); ``tension``, ``length``, ``attachment_leading``,
        ``attachment_trailing`` (towline); ``time_constant``, ``gains`` (a dict k_psi, k_v, k_r, k_y),
        ``rudder_limit`` (controller); an initial state by name (``y1=0.05``, names
        :data:`towfmu.names.STATE_NAMES`). ``time_constant`` replaces given gains and vice versa.

    Returns
    -------
    Scenario
        Validated; ``scenario.source`` is its normalised dict, ``scenario.user_units`` its units.

    Raises
    ------
    ScenarioError
        Naming the field and the reason, for invalid input or an unknown override (with a "did you
        mean" suggestion).

    Examples
    --------
    >>> sc = towfmu.load_scenario("unstable", tension=0.02)
    >>> sc.towline.tension
    0.02
    >>> towfmu.load_scenario("unstable", tensoin=0.02)
    Traceback (most recent call last):
    ...
    towfmu.errors.ScenarioError: tensoin: unknown override; did you mean 'tension'? known: ...
    """
    for key in overrides:
        if key not in _OVERRIDE_SECTIONS:
            raise ScenarioError(
                key,
                f"unknown override; {_did_you_mean(key, list(_OVERRIDE_SECTIONS))}known: {', '.join(_OVERRIDE_SECTIONS)}",
            )
    if isinstance(source, Scenario):
        if not overrides:
            return source
        data: Any = scenario_to_dict(source)
        origin = source.name
    elif isinstance(source, (str, os.PathLike)):
        from towfmu.scenario import load_scenario as _load
        from towfmu.scenario import resolve_scenario_path

        path = resolve_scenario_path(
            Path(source) if not isinstance(source, str) else source
        )  # a bare name ("unstable"): the bundled scenario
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
        section = _OVERRIDE_SECTIONS[key]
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
    fmu_dir: Optional[PathLike] = None,
    progress: Progress = False,
    keep: Optional[int] = KEEP_ROWS,
    step_timeout: Optional[float] = DEFAULT_STEP_TIMEOUT,
    **overrides: Any,
) -> SimulationResult:
    """Run a scenario in one engine and return its time series.

    Parameters
    ----------
    scenario : ScenarioLike
        See :func:`load_scenario`.
    engine : {"master", "reference", "libcosim", "ecos"}
        ``master``: towfmu's co-simulation master on fmpy (the scenario's ``simulation.master``
        algorithm); ``reference``: the monolithic ``solve_ivp`` solution of the same equations (DOP853,
        rtol 1e-11); ``libcosim`` / ``ecos``: the scenario's SSP package in those engines (Jacobi,
        extras ``engines``).
    fmu_dir : str or os.PathLike, optional
        Where the built FMUs are (default: :func:`towfmu.fmu.catalog.default_fmu_dir`).
    progress : bool or callable, default False
        The master: True shows a tqdm bar; a callable is called as ``progress(t_done, t_stop)``
        [the scenario's time unit].
    keep : int or None, default 20000
        The master: the most output rows the result keeps in memory (:data:`towfmu.names.KEEP_ROWS`,
        as the command line; a longer run's rows are thinned evenly, the first and the last kept;
        ``result.extras["rows"]`` counts them all). None keeps every row (about 96 bytes a row).
    step_timeout : float or None, default 60
        The master: the longest one macro step may take [s] (None or 0: no limit); a longer step
        stops the run as an FMU failure (``completed`` False, the rows so far kept).
    **overrides
        As :func:`load_scenario` (``stop_time=20``, ``master="gauss-seidel"``, ``y1=0.05``, ...);
        one the engine would ignore is refused (``master`` and ``step_size`` for the reference
        solver, ``master`` for libcosim and ecos, which run Jacobi).

    Returns
    -------
    SimulationResult
        ``time`` (n,) [s or L/U]; ``signals``: dict of (n,) arrays keyed by
        :data:`towfmu.names.SIGNAL_NAMES` (angles in rad), also as ``run["y1"]``; ``completed``
        (False if the run had to stop), ``message``, ``stop_time_reached``, ``wall_time`` [s];
        ``units`` names each.

    Raises
    ------
    ScenarioError
        For an invalid scenario, override (or one the engine would ignore), engine or ``keep``.
    FmuMissingError
        When the FMUs are not built (``towfmu build``).

    Examples
    --------
    >>> run = towfmu.simulate("unstable", stop_time=1, y1=0.02)
    >>> run.completed, len(run["time"]), float(run["y1"][0])
    (True, 11, 0.02)
    >>> run.to_pandas().columns[:3].tolist()
    ['time', 'y1', 'y2']
    """
    if engine not in ENGINE_NAMES:
        raise ScenarioError("engine", f"unknown engine {engine!r}; {_did_you_mean(engine, ENGINE_NAMES)}"
                                      f"known: {', '.join(ENGINE_NAMES)}")  # fmt: skip
    ignored = {"reference": ("master", "step_size"), "libcosim": ("master",), "ecos": ("master",)}.get(engine, ())
    _check_overrides(overrides, [k for k in _OVERRIDE_SECTIONS if k not in ignored], f"the {engine} engine")
    sc = load_scenario(scenario, **overrides)
    result: SimulationResult
    if engine != "master":  # the other engines: progress at the start and the end
        result = _staged(progress, sc.name, lambda: _other_engine(sc, engine, fmu_dir), sc.simulation.stop_time)
    else:
        from towfmu.engines.master import simulate_scenario

        if keep is not None and (isinstance(keep, bool) or int(keep) != keep or keep < 4):
            raise ScenarioError("keep", f"must be a whole number >= 4 or None, got {keep!r}")
        callback, bar = _progress_callback(progress, sc.name)
        try:
            result = simulate_scenario(sc, fmu_dir=_path(fmu_dir), progress=callback, max_rows=keep,
                                       step_timeout=step_timeout or None)  # fmt: skip
        finally:
            if bar is not None:
                bar.close()
    result.user_units = sc.user_units
    return result


def _other_engine(sc: Scenario, engine: str, fmu_dir: Optional[PathLike]) -> SimulationResult:
    """The run of ``sc`` in the reference ODE solver, libcosim or ecos."""
    if engine == "reference":
        from towfmu.engines.reference import solve_reference

        return solve_reference(sc)  # a pair's PairOde, a chain's ChainOde
    from towfmu.engines.common import run_engine
    from towfmu.ssp import scenario_ssp_bytes

    sim = sc.simulation
    with tempfile.TemporaryDirectory(prefix="towfmu-") as tmp:
        path = Path(tmp) / f"{sc.name}.ssp"
        path.write_bytes(scenario_ssp_bytes(sc, _path(fmu_dir)))
        out: SimulationResult = run_engine(engine, path, sim.stop_time, sim.step_size, sim.output_every)
        return out


def linearize(
    scenario: ScenarioLike,
    method: str = "cosim",
    *,
    loop: str = "closed",
    fmu_dir: Optional[PathLike] = None,
    progress: Progress = False,
    **overrides: Any,
) -> LinearModel:
    """The 8x8 linear model of the coupled pair at straight-line towing, and its eigen-analysis.

    Parameters
    ----------
    scenario : ScenarioLike
        See :func:`load_scenario`.
    method : {"cosim", "analytic"}
        ``cosim``: perturb the coupled FMUs (the extractor: step map of the second-order master,
        Richardson-extrapolated; error estimate reported); ``analytic``: the thesis' closed form
        (Appendix H), written independently of the FMUs on purpose.
    loop : {"closed", "open"}
        ``closed``: the autopilot's feedback in A (B has no column); ``open``: the gains zero and the
        rudder angle delta [rad] the input, B (8, 1) (a chain of N ships: (4N, 1), states in
        :func:`towfmu.names.chain_state_order`; ``cosim``: the hulls' rates perturbed through the
        leading hull's rudder input). Closing ``open`` with the scenario's gains, A - B k, gives
        ``closed`` (see :func:`towfmu.linear.state_space.feedback_row`).
    fmu_dir : str or os.PathLike, optional
        Where the built FMUs are (``cosim``).
    progress : bool or callable, default False
        True: a tqdm bar; a callable is called as ``progress(done, 1)`` at the start and the end.
    **overrides
        As :func:`load_scenario`, of the towline and the gains only (``tension``, ``length``,
        ``attachment_leading``, ``attachment_trailing``, ``time_constant``, ``gains``): the model is
        at straight-line towing, so initial states, the simulation settings and the rudder limit
        would be ignored and are refused.

    Returns
    -------
    LinearModel
        ``A``/``jacobian`` (8, 8) [per L/U] and ``B`` (8, m), ``C`` = I, ``D`` = 0, in
        ``state_order`` (:data:`towfmu.names.STATE_ORDER`); ``eigenvalues`` (8,) [per L/U];
        ``degree_of_stability`` [per L/U] (largest real part; > 0 unstable); ``stable``;
        ``error_estimate`` (0 for the closed form); ``warnings``; ``to_control()``.

    Raises
    ------
    ScenarioError
        For an invalid scenario, method or loop, or an override the model would ignore.

    Examples
    --------
    >>> lin = towfmu.linearize("unstable", method="analytic")
    >>> lin.A.shape, lin.B.shape, round(lin.degree_of_stability, 6)
    ((8, 8), (8, 0), 0.013783)
    >>> open_ = towfmu.linearize("unstable", method="analytic", loop="open")
    >>> open_.B.shape, open_.input_names
    ((8, 1), ('delta',))
    """
    if method not in LINEARIZE_METHODS:
        raise ScenarioError("method", f"unknown method {method!r}; {_did_you_mean(method, LINEARIZE_METHODS)}"
                                      f"known: {', '.join(LINEARIZE_METHODS)}")  # fmt: skip
    if loop not in LOOPS:
        raise ScenarioError("loop", f"must be one of {', '.join(LOOPS)}, got {loop!r}")
    _check_overrides(overrides, _LINEAR_OVERRIDES, "linearize")
    sc = load_scenario(scenario, **overrides)
    return _staged(progress, f"linearize {sc.name}", lambda: _linearize(sc, method, loop, _path(fmu_dir), None))


def _linearize(sc: Scenario, method: str, loop: str, fmu_dir: Optional[Path], linearizer: Optional[Linearizer]
               ) -> LinearModel:  # fmt: skip
    """:func:`linearize` of a loaded scenario, with a given Linearizer (a Session's) or a new one."""
    from towfmu.linear.eigen import eigen_analysis
    from towfmu.linear.extract import LinearModel
    from towfmu.linear.state_space import INPUT_NAMES, open_loop

    if method == "analytic":
        from towfmu.linear.stability import analytic_jacobian
        from towfmu.names import STATE_ORDER, chain_state_order

        order = tuple(chain_state_order(sc.n_ships)) if sc.is_chain else STATE_ORDER  # a chain's: psi1, v1, ...
        if loop == "open":
            A, B = open_loop(sc)
            model = LinearModel(A, eigen_analysis(A, order), "analytic", {}, 0.0, 0.0, 0.0, input_matrix=B,
                                input_names=INPUT_NAMES, loop="open", state_order=order)  # fmt: skip
        else:
            if sc.is_chain:  # the 4N x 4N closed form
                from towfmu.linear.chain_stability import chain_analytic_jacobian

                A = chain_analytic_jacobian(sc)
            else:
                A = analytic_jacobian(sc)
            model = LinearModel(A, eigen_analysis(A, order), "analytic", {}, 0.0, 0.0, 0.0, state_order=order)
        model.user_units = sc.user_units
        return model
    from towfmu.linear.extract import Linearizer
    from towfmu.system import towing_chain

    system = towing_chain(sc)  # the pair, or a chain of N ships
    own = linearizer is None
    lin = Linearizer(system, fmu_dir) if linearizer is None else linearizer
    try:
        overrides = {name: dict(c.parameters) for name, c in system.components.items()}
        if loop == "open":
            overrides["controller"] = {**overrides["controller"], **{k: 0.0 for k in GAIN_NAMES}}
        model = lin.linearize(overrides=overrides)
        if loop == "open":
            model.input_matrix = lin.input_column(overrides=overrides).reshape(-1, 1)
            model.input_names = INPUT_NAMES
            model.loop = "open"
    finally:
        if own:
            lin.close()
    model.user_units = sc.user_units
    return model


def stability_report(
    scenario: ScenarioLike,
    method: str = "both",
    *,
    fmu_dir: Optional[PathLike] = None,
    margins: bool = True,
    progress: Progress = False,
    **overrides: Any,
) -> Union[StabilityReport, ChainStabilityReport]:
    """The stability verdict that ``towfmu run`` prints.

    Parameters
    ----------
    scenario : ScenarioLike
        See :func:`load_scenario`.
    method : {"both", "cosim", "analytic"}
        How the coupled 8x8 is obtained; "both" also reports their largest difference.
    fmu_dir : str or os.PathLike, optional
        Where the built FMUs are.
    margins : bool, default True
        Also the margins (:mod:`towfmu.nonlinear.margins`: critical TC, T, l, xp1, xp2, least-damped
        mode, nearest Hopf point, a sentence) and the sensitivities (:mod:`towfmu.studies.sensitivity`).
    progress : bool or callable, default False
        As :func:`linearize`.
    **overrides
        As :func:`linearize` (the towline and the gains).

    Returns
    -------
    StabilityReport or ChainStabilityReport
        ``format()`` (also ``str``) gives the text, ``to_json_dict()`` what ``linear.json`` holds; a
        chain of N ships' scenario gives a :class:`~towfmu.linear.chain_stability.ChainStabilityReport`
        (no margins yet).

    Raises
    ------
    ScenarioError
        For an invalid scenario or method, or an override the analysis would ignore.

    Examples
    --------
    >>> rep = towfmu.stability_report("unstable", method="analytic", margins=False)
    >>> rep.analysis.verdict, rep.classical.stable
    ('unstable', True)
    """
    from towfmu.linear.stability import LINEARIZE_CHOICES
    from towfmu.linear.stability import stability_report as _report

    if method not in LINEARIZE_CHOICES:
        raise ScenarioError("method", f"unknown method {method!r}; {_did_you_mean(method, LINEARIZE_CHOICES)}"
                                      f"known: {', '.join(LINEARIZE_CHOICES)}")  # fmt: skip
    _check_overrides(overrides, _LINEAR_OVERRIDES, "stability_report")
    sc = load_scenario(scenario, **overrides)
    if sc.is_chain:  # a ChainStabilityReport; the margins are a pair's only for now (its text says so)
        from towfmu.linear.chain_stability import chain_stability_report

        return _staged(
            progress, f"stability {sc.name}", lambda: chain_stability_report(sc, method, fmu_dir=_path(fmu_dir))
        )  # type: ignore[no-any-return]

    def run() -> StabilityReport:
        report = _report(sc, method, fmu_dir=_path(fmu_dir))
        if margins:
            from towfmu.nonlinear.margins import attach_margins

            attach_margins(report, sc)
        return report

    return _staged(progress, f"stability {sc.name}", run)


def load_study(spec: SpecLike, kind: Optional[str] = None) -> Union[SweepSpec, RegionSpec]:
    """A validated sweep or region spec.

    Parameters
    ----------
    spec : SweepSpec, RegionSpec, str, os.PathLike or Mapping
        A spec object, a JSON file, a bundled spec's name (``"appendix_l"``) or a dict; a dict's
        ``base`` may be a Scenario, a path, a bundled scenario's name (``"unstable"``) or a scenario dict.
    kind : {"sweep", "region"}, optional
        Require that kind.

    Returns
    -------
    SweepSpec or RegionSpec

    Raises
    ------
    ScenarioError
        Naming the field and the reason.

    Examples
    --------
    >>> s = towfmu.load_study({"base": "unstable", "vary": {"parameter": "tc", "values": [1.0, 2.0]}})
    >>> type(s).__name__, s.vary.name, s.base.towline.tension
    ('SweepSpec', 'tc', 0.005)
    """
    from towfmu.studies.spec import RegionSpec, SweepSpec, load_spec, parse_spec

    if isinstance(spec, (SweepSpec, RegionSpec)):
        if kind is not None and spec.kind != kind:
            raise ScenarioError("study", f"expected a {kind} spec, got a {spec.kind} spec")
        return spec
    if isinstance(spec, (str, os.PathLike)):
        return load_spec(Path(spec) if not isinstance(spec, str) else spec, kind=kind)
    if isinstance(spec, Mapping):
        return parse_spec(dict(spec), origin="<dict>", kind=kind, base_dir=Path.cwd())
    raise ScenarioError("spec", f"expected a study spec, a path or a dict, got {type(spec).__name__}")


def sweep(
    spec: SpecLike,
    *,
    method: Optional[str] = None,
    workers: Optional[int] = None,
    progress: Progress = False,
    fmu_dir: Optional[PathLike] = None,
) -> SweepResult:
    """The degree of stability against one parameter (and a family of series parameters).

    Parameters
    ----------
    spec : SweepSpec, str, os.PathLike or Mapping
        See :func:`load_study` (``kind`` "sweep"; e.g. ``"appendix_i"``).
    method : {"analytic", "cosim"}, optional
        The closed form, batched (the spec's default), or the extractor at each point.
    workers : int, optional
        Local processes, >= 1 (default: inline for one task, else one per core).
    progress : bool or callable, default False
        True: a tqdm bar; a callable is called as ``progress(tasks_done, tasks)``.
    fmu_dir : str or os.PathLike, optional
        Where the built FMUs are (``cosim``).

    Returns
    -------
    SweepResult
        ``x`` (n,) the varied parameter, ``combinations`` (the series values of each curve),
        ``degree`` and ``frequency`` (n_curves, n) [per L/U], ``zero_crossings()``.

    Raises
    ------
    ScenarioError
        For an invalid spec, method or ``workers``.

    Examples
    --------
    >>> res = towfmu.sweep({"base": "unstable", "vary": {"parameter": "tc", "values": [0.5, 1.0, 2.0, 4.0]}})
    >>> res.degree.shape, [c["direction"] for c in res.zero_crossings()[0]]
    ((1, 4), ['stable->unstable'])
    """
    from towfmu.studies.sweep import run_sweep

    s = load_study(spec, kind="sweep")
    executor = _executor(workers, progress)
    try:
        return run_sweep(s, method=method, executor=executor, fmu_dir=fmu_dir)  # type: ignore[arg-type]
    finally:
        if executor is not None:
            executor.close()


def stability_region(
    spec: SpecLike,
    *,
    method: Optional[str] = None,
    root: Optional[str] = None,
    workers: Optional[int] = None,
    progress: Progress = False,
    fmu_dir: Optional[PathLike] = None,
) -> RegionResult:
    """Where the degree of stability changes sign, e.g. the critical TC against the towline length
    per tension (thesis Figure 14).

    Parameters
    ----------
    spec : RegionSpec, str, os.PathLike or Mapping
        See :func:`load_study` (``kind`` "region"; e.g. ``"appendix_l"``).
    method : {"analytic", "cosim"}, optional
        As :func:`sweep`.
    root : {"exact", "grid"}, optional
        ``exact``: each crossing solved to 1e-10 (default); ``grid``: linear interpolation on the
        scan, as the thesis read its plots.
    workers : int, optional
        Local processes, >= 1.
    progress : bool or callable, default False
        As :func:`sweep`.
    fmu_dir : str or os.PathLike, optional
        Where the built FMUs are (``cosim``).

    Returns
    -------
    RegionResult
        ``value`` (c,) the crossings of the scanned parameter, ``direction`` (c,) +1
        stable->unstable / -1, ``frequency`` (c,) of the critical eigenvalue, ``point`` (c,) the
        outer point of each, ``degree`` (k, ny) the scanned map [per L/U].

    Raises
    ------
    ScenarioError
        For an invalid spec, method, root or ``workers``.

    Examples
    --------
    >>> reg = towfmu.stability_region({"base": "unstable", "x": {"parameter": "length", "values": [1.0, 2.0]},
    ...                                "y": {"parameter": "tc", "start": 0.2, "stop": 6.0, "step": 0.2}})
    >>> reg.value.size, reg.to_pandas().columns.tolist()
    (2, ['length', 'tc_crit', 'direction', 'critical_frequency'])
    """
    from towfmu.studies.region import find_region

    s = load_study(spec, kind="region")
    executor = _executor(workers, progress)
    try:
        return find_region(s, method=method, root=root, executor=executor, fmu_dir=fmu_dir)  # type: ignore[arg-type]
    finally:
        if executor is not None:
            executor.close()


def design_autopilot(
    spec: SpecLike, *, write_to: Optional[PathLike] = None, progress: Progress = False
) -> DesignResult:
    """The leading ship's four gains that minimise the worst degree of stability over an envelope
    (tension, length, attachment points, speed, coefficient uncertainty) within a rudder-effort limit.

    Parameters
    ----------
    spec : DesignSpec, str, os.PathLike or Mapping
        A design spec object, a JSON file, a bundled design's name (``"unstable_tc12"``) or a dict
        (see docs/autopilot-design.md); its ``base`` may be a bundled scenario's name.
    write_to : str or os.PathLike, optional
        Also write design.json and the margin maps there.
    progress : bool or callable, default False
        As :func:`linearize` (the start and the end).

    Returns
    -------
    DesignResult
        ``gains`` (k_psi, k_v, k_r, k_y), ``worst_degree_of_stability`` [per L/U], ``worst_at``,
        ``effort`` (peak rudder angle [rad]), ``effort_limit``, ``degrees`` (every plant),
        ``pole_placement`` and ``best_pole_placement`` (the references), ``controller()`` (the block a
        scenario accepts).

    Raises
    ------
    ScenarioError
        For an invalid spec.

    Examples
    --------
    >>> d = towfmu.design_autopilot({"base": "unstable", "effort": {"pole_placement_time_constant": 1.2},
    ...                              "starts": 1, "candidates": 8})
    >>> d.stable_everywhere, sorted(d.controller()["gains"])
    (True, ['k_psi', 'k_r', 'k_v', 'k_y'])
    """
    from towfmu.studies.design import design_autopilot as _design
    from towfmu.studies.design_spec import DesignSpec, load_design_spec, parse_design_spec

    if isinstance(spec, DesignSpec):
        s = spec
    elif isinstance(spec, Mapping):
        s = parse_design_spec(spec, base_dir=Path.cwd())
    elif isinstance(spec, (str, os.PathLike)):
        s = load_design_spec(Path(spec) if not isinstance(spec, str) else spec)
    else:
        raise ScenarioError("spec", f"expected a design spec, a path or a dict, got {type(spec).__name__}")
    result = _staged(progress, f"design {s.name}", lambda: _design(s))
    if write_to is not None:
        from towfmu.studies.design_output import write_design

        write_design(result, Path(write_to))
    return result


def uncertainty(
    scenario: ScenarioLike,
    spread: Union[float, str, None] = None,
    samples: Optional[int] = None,
    *,
    spec: Union[str, os.PathLike[str], Mapping[str, Any], UncertaintySpec, None] = None,
    distribution: Optional[str] = None,
    seed: Optional[int] = None,
    gains: Optional[str] = None,
    tc_samples: int = 2000,
    sobol: Optional[int] = None,
    region: Optional[str] = None,
    region_samples: int = 1000,
    workers: Optional[int] = None,
    progress: Progress = False,
) -> UncertaintyResult:
    """The probability that the tow is unstable when the hydrodynamic coefficients are uncertain
    (``towfmu uncertainty``).

    Parameters
    ----------
    scenario : ScenarioLike
        The nominal tow (see :func:`load_scenario`).
    spread : float or str, optional
        The relative spread of every uncertain coefficient (0.2, ``"20%"``, or ``"clarke"``: each
        from the Clarke regressions' scatter); default the spec's, else 20 %.
    samples : int, optional
        Monte Carlo samples (default 100000).
    spec : str, os.PathLike, Mapping or UncertaintySpec, optional
        Per-coefficient spreads or a relative covariance (see docs/uncertainty.md).
    distribution : {"normal", "uniform"}, optional
    seed : int, optional
        The random seed (the same samples in every process).
    gains : {"retune", "fixed"}, optional
        Pole placement redone on each sampled leading ship, or the nominal gains kept.
    tc_samples : int, default 2000
        Samples of the critical time constant (0 to skip).
    sobol : int, optional
        The Sobol base count, a power of 2 (None: no Sobol indices).
    region : {"length", "tension"}, optional
        Also P(unstable) over (that parameter, TC).
    region_samples : int, default 1000
    workers : int, optional
        Local processes, >= 1 (default: this process).
    progress : bool or callable, default False
        As :func:`sweep`.

    Returns
    -------
    UncertaintyResult
        ``probability``, ``wilson`` (its 95 % interval), ``degree`` (samples,) [per L/U],
        ``tc_crit``, ``sobol``, ``region``; ``describe()`` the text, ``to_json_dict()``
        uncertainty.json.

    Raises
    ------
    ScenarioError
        For an invalid scenario, spec, spread or ``workers``.

    Examples
    --------
    >>> u = towfmu.uncertainty("stable", spread=0.1, samples=200, tc_samples=0, seed=1)
    >>> u.degree.shape, 0.0 <= u.probability <= 1.0
    ((200,), True)
    """
    from towfmu.studies.uncertainty import check_nominal, run_uncertainty
    from towfmu.studies.uncertainty_spec import UncertaintySpec, load_uncertainty_spec, parse_spread

    _check_workers(workers)
    sc = load_scenario(scenario)
    overrides: dict[str, Any] = {"samples": samples, "seed": seed, "distribution": distribution, "gains": gains}
    if spread is not None:
        clarke = isinstance(spread, str) and spread.strip().lower() == "clarke"
        overrides["spread"] = "clarke" if clarke else parse_spread(spread, "spread")
    if isinstance(spec, UncertaintySpec):
        if any(v is not None for v in overrides.values()):
            raise ScenarioError("spec", "give the spread, samples, ... in the spec object, or pass a dict")
        s = spec
    else:
        source: Union[str, Path, Mapping[str, Any]] = (
            {} if spec is None else spec if isinstance(spec, (str, Mapping)) else Path(spec)
        )
        s = load_uncertainty_spec(source, **overrides)
    if sobol is not None and (sobol < 1 or sobol & (sobol - 1)):
        raise ScenarioError("sobol", f"must be a power of 2, got {sobol}")
    check_nominal(sc, s)
    from towfmu.studies.executors import make_executor

    ex = make_executor(workers=workers if workers is not None else 1, progress=_executor_progress(progress))
    with ex:
        return run_uncertainty(sc, s, ex, tc_samples=tc_samples, sobol_n=sobol, region=region,
                               region_samples=region_samples)  # fmt: skip


def limit_cycle(scenario: ScenarioLike, *, progress: Progress = False, **options: Any) -> LimitCycleResult:
    """How the motion of a scenario ends: decays, a limit cycle (amplitudes, period, rudder
    saturation), grows or diverges, from a long co-simulation extended until the envelope settles.

    Parameters
    ----------
    scenario : ScenarioLike
        See :func:`load_scenario`.
    progress : bool or callable, default False
        True: a tqdm bar; a callable is called as ``progress(done, 1)`` at the start and the end.
    **options
        Of :func:`towfmu.nonlinear.cycle.limit_cycle`: ``step_size`` [L/U], ``master``,
        ``initial_time``, ``max_time`` [L/U], ``growth``, ``signal``, ``tolerance``,
        ``window_periods``, ``engine`` ("cosim" or "reference"), ``fmu_dir``, ``hopf``,
        ``keep_result``; an unknown one is refused with a suggestion.

    Returns
    -------
    LimitCycleResult
        ``verdict`` (the motion), ``linear`` (the linear prediction), ``hopf`` (the nearest Hopf
        point), ``normal_form``, ``segments``, ``result`` (the whole run).

    Raises
    ------
    ScenarioError
        For an invalid scenario or option.

    Examples
    --------
    >>> lc = towfmu.limit_cycle("stable", engine="reference", max_time=200, hopf=False)
    >>> lc.verdict.verdict
    'decays'
    """
    import inspect

    from towfmu.nonlinear.cycle import limit_cycle as _limit_cycle

    known = [p for p in inspect.signature(_limit_cycle).parameters if p != "scenario"]
    for key in options:
        if key not in known:
            raise ScenarioError(key, f"unknown option; {_did_you_mean(key, known)}known: {', '.join(known)}")
    sc = load_scenario(scenario)
    result = _staged(progress, f"limit cycle {sc.name}", lambda: _limit_cycle(sc, **options))
    result.user_units = sc.user_units
    return result


def hopf_points(
    scenario: ScenarioLike, tc_range: tuple[float, float] = (0.05, 20.0), n: int = 160, *, progress: Progress = False
) -> HopfPoints:
    """Every critical control time constant TC in ``tc_range`` of the scenario's tow, each with the
    first Lyapunov coefficient of its Hopf bifurcation.

    Parameters
    ----------
    scenario : ScenarioLike
        See :func:`load_scenario`.
    tc_range : tuple of float, default (0.05, 20.0)
        The TC range searched [L/U].
    n : int, default 160
        Log-spaced scan points before the crossings are refined.
    progress : bool or callable, default False
        As :func:`linearize`.

    Returns
    -------
    HopfPoints
        A list of :class:`~towfmu.nonlinear.normal_form.HopfPoint` (``tc`` [L/U], ``direction``,
        ``frequency``, ``l1``: < 0 supercritical, > 0 subcritical, ``kind``) with ``units``,
        ``to_pandas()`` and ``to_json_dict()``.

    Raises
    ------
    ScenarioError
        For an invalid scenario.

    Examples
    --------
    >>> pts = towfmu.hopf_points("unstable")
    >>> [(round(p.tc, 3), p.kind) for p in pts]
    [(1.084, 'subcritical')]
    """
    from towfmu.nonlinear.normal_form import hopf_points as _hopf_points

    sc = load_scenario(scenario)
    return _staged(progress, f"Hopf points {sc.name}", lambda: _hopf_points(sc, tc_range, n))


def build_fmus(
    out_dir: Optional[PathLike] = None, *, names: Optional[Sequence[str]] = None, force: bool = False
) -> list[BuildOutcome]:
    """Build the four FMUs (or ``names``); FMUs whose sources did not change are skipped.

    Parameters
    ----------
    out_dir : str or os.PathLike, optional
        Default :func:`towfmu.fmu.catalog.default_fmu_dir`.
    names : sequence of str, optional
        FMU identifiers (default all, :data:`towfmu.fmu.catalog.FMUS`).
    force : bool, default False
        Rebuild even when up to date.

    Returns
    -------
    list of BuildOutcome
        ``identifier``, ``path``, ``built``.

    Raises
    ------
    BuildError
        When the toolchain fails.

    Examples
    --------
    >>> sorted(o.identifier for o in towfmu.build_fmus())  # doctest: +SKIP
    ['Controller', 'LeadingHull', 'Towline', 'TrailingHull']
    """
    from towfmu.fmu.build import build_all
    from towfmu.fmu.catalog import FMUS

    return list(build_all(_path(out_dir), tuple(names) if names else tuple(FMUS), force=force))


def export_ssp(scenario: ScenarioLike, path: PathLike, *, fmu_dir: Optional[PathLike] = None, **overrides: Any) -> Path:
    """Write the scenario's towing pair as an SSP 1.0 package (the four FMUs, the connections, the
    parameter set, the experiment) for other FMI/SSP tools.

    Parameters
    ----------
    scenario : ScenarioLike
        See :func:`load_scenario`.
    path : str or os.PathLike
        The ``.ssp`` file to write.
    fmu_dir : str or os.PathLike, optional
        Where the built FMUs are.
    **overrides
        As :func:`load_scenario`.

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    ScenarioError
        For an invalid scenario.

    Examples
    --------
    >>> import tempfile, os
    >>> with tempfile.TemporaryDirectory() as d:
    ...     towfmu.export_ssp("unstable", os.path.join(d, "u.ssp")).suffix
    '.ssp'
    """
    from towfmu.ssp import scenario_ssp_bytes

    sc = load_scenario(scenario, **overrides)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(scenario_ssp_bytes(sc, _path(fmu_dir)))
    return out


class Session:
    """Keeps the FMUs loaded and instantiated across calls: repeated simulations and co-simulation
    linearisations of tows with the same structure reuse the instances (reset and re-initialised with
    each scenario's parameters) instead of loading the FMUs again. A context manager; ``close()``
    frees every instance.

    Parameters
    ----------
    fmu_dir : str or os.PathLike, optional
        Where the built FMUs are.

    Examples
    --------
    >>> with towfmu.Session() as s:
    ...     a = s.simulate("unstable", stop_time=1)
    ...     b = s.simulate("unstable", stop_time=1, tension=0.02)
    ...     lin = s.linearize("unstable")
    ...     held = len(s)
    >>> held, bool((a["y1"] == towfmu.simulate("unstable", stop_time=1)["y1"]).all())
    (2, True)
    """

    def __init__(self, fmu_dir: Optional[PathLike] = None) -> None:
        self.fmu_dir = _path(fmu_dir)
        self._executions: dict[Any, Execution] = {}
        self._linearizers: dict[Any, Linearizer] = {}

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __len__(self) -> int:
        """The sets of FMU instances held."""
        return len(self._executions) + len(self._linearizers)

    def close(self) -> None:
        """Free every FMU instance the session holds."""
        for lin in self._linearizers.values():
            lin.close()
        for ex in self._executions.values():
            ex.close()
        self._linearizers.clear()
        self._executions.clear()

    @staticmethod
    def _key(system: Any) -> Any:
        from towfmu.linear.extract import system_scale

        comps = tuple((n, c.fmu, c.guid) for n, c in system.components.items())
        return comps, tuple(system.connections), tuple(system.guards), system_scale(system)

    def simulate(self, scenario: ScenarioLike, *, progress: Progress = False, keep: Optional[int] = KEEP_ROWS,
                 step_timeout: Optional[float] = DEFAULT_STEP_TIMEOUT, **overrides: Any) -> SimulationResult:  # fmt: skip
        """As :func:`simulate` with the master, on the session's instances.

        Parameters
        ----------
        scenario : ScenarioLike
        progress, keep, step_timeout, **overrides
            As :func:`simulate`.

        Returns
        -------
        SimulationResult
        """
        import math

        from towfmu.master.execution import Execution
        from towfmu.system import towing_chain

        sc = load_scenario(scenario, **overrides)
        if keep is not None and (isinstance(keep, bool) or int(keep) != keep or keep < 4):
            raise ScenarioError("keep", f"must be a whole number >= 4 or None, got {keep!r}")
        system = towing_chain(sc)
        key = self._key(system)
        ex = self._executions.get(key)
        if ex is None:
            ex = self._executions[key] = Execution(system, self.fmu_dir)
        sim = sc.simulation
        every = int(round(sim.output_interval / sim.step_size))
        if every < 1 or not math.isclose(every * sim.step_size, sim.output_interval, rel_tol=1e-9):
            raise ScenarioError("simulation.output_interval", f"{sim.output_interval:g} is not a whole number of steps")
        ex.initialize(0.0, {name: dict(c.parameters) for name, c in system.components.items()})
        callback, bar = _progress_callback(progress, sc.name)
        try:
            result = ex.run(sim.stop_time, sim.step_size, sim.master, every, progress=callback, max_rows=keep,
                            step_timeout=step_timeout or None)  # fmt: skip
        finally:
            if bar is not None:
                bar.close()
        result.user_units = sc.user_units
        return result

    def linearize(self, scenario: ScenarioLike, method: str = "cosim", *, loop: str = "closed",
                  **overrides: Any) -> LinearModel:  # fmt: skip
        """As :func:`linearize`, on the session's instances (``cosim``).

        Parameters
        ----------
        scenario : ScenarioLike
        method, loop, **overrides
            As :func:`linearize`.

        Returns
        -------
        LinearModel
        """
        from towfmu.linear.extract import Linearizer
        from towfmu.system import towing_chain

        if method not in LINEARIZE_METHODS:
            raise ScenarioError("method", f"unknown method {method!r}; known: {', '.join(LINEARIZE_METHODS)}")
        if loop not in LOOPS:
            raise ScenarioError("loop", f"must be one of {', '.join(LOOPS)}, got {loop!r}")
        _check_overrides(overrides, _LINEAR_OVERRIDES, "linearize")
        sc = load_scenario(scenario, **overrides)
        lin = None
        if method == "cosim":
            system = towing_chain(sc)
            key = self._key(system)
            lin = self._linearizers.get(key)
            if lin is None:
                lin = self._linearizers[key] = Linearizer(system, self.fmu_dir)
        return _linearize(sc, method, loop, self.fmu_dir, lin)
