"""documentation/index.html of each FMU, and the plain table of the pair's connections.

Everything listed comes from the one place it is defined: the variables (name,
causality, variability, unit, meaning, default) from the component's
``variables()`` (towfmu/physics/components.py, descriptions.py), the units from
descriptions.UNIT_DEFINITIONS, the connections and instance names from
towfmu/system.py. Only the equations are restated here, in words, from
towfmu/physics/equations.py.
"""

from __future__ import annotations

import html
from typing import List, Mapping, Optional, Sequence, Tuple

from towfmu.fmu.catalog import FmuSpec
from towfmu.fmu.loader import Loader, host_requirements
from towfmu.physics.descriptions import UNIT_DEFINITIONS, UNIT_MEANINGS
from towfmu.system import PAIR_CONNECTIONS, PAIR_INSTANCES, Connection

DOCUMENTATION_MEMBER = "documentation/index.html"

_HULL = """\
Sway and yaw of one hull. The equations are the thesis' prime (nondimensional) form, lengths in
ship lengths L and time in T = L/U; the FMU's variables are SI, as declared (m, s, rad, N), and
it converts its inputs, states and step with the parameters L, U and rho (with the defaults
L = 1 m, U = 1 m/s, rho = 2 kg/m3 every factor is 1: SI values are the prime values):

  (m - Yvdot) v' - Yrdot r'  = Yv v + (Yr - m u) r + Y_ext
  -Nvdot v' + (Iz - Nrdot) r' = Nv v + Nr r + N_ext
  psi' = r
  y'   = u sin(psi) + v cos(psi)

The outputs v_dot, r_dot, psi_dot, y_dot are these rates at the current state and inputs; the model
description declares each as the derivative of its state (the FMI derivative attribute, and
ModelStructure/Derivatives, with the states and inputs each depends on), so a master can
extrapolate the outputs across a step with them.

Signs: y (and v) are positive to starboard, psi and r positive turning to starboard (clockwise seen
from above), so that y' = u sin(psi) + v cos(psi). Positive gamma: the towline points to starboard.

"""

MODELS = {
    "LeadingHull": (
        "The leading ship of the towing pair (SLICE's data by default), with a rudder.",
        _HULL
        + """\
The towline, attached xp1 = attachment aft of amidships, pulls back with tension T at angle gamma;
the rudder adds its load:

  Y_ext =      T sin(psi + gamma) + Ydelta delta
  N_ext = -xp1 T sin(psi + gamma) + Ndelta delta

A positive rudder angle delta turns the ship to port: with the default (SLICE) coefficients
Ndelta < 0, so delta > 0 makes r and psi negative (tests/test_fmu_docs.py checks it on this FMU).

Each communication step is integrated with classical RK4 in equal substeps no longer than
max_substep, the inputs held over the step.""",
    ),
    "TrailingHull": (
        "The trailing (towed) ship of the pair (Kaimalino's data by default).",
        _HULL
        + """\
The towline, attached xp2 = attachment forward of amidships, pulls forward with tension T at angle gamma:

  Y_ext =     -T sin(psi + gamma)
  N_ext = -xp2 T sin(psi + gamma)

Each communication step is integrated with classical RK4 in equal substeps no longer than
max_substep, the inputs held over the step.""",
    ),
    "MiddleHull": (
        "A towed ship in the middle of a chain (a tandem tow), which tows the next one (Kaimalino's data by default).",
        _HULL
        + """\
The line ahead, attached xf = attachment forward of amidships, pulls forward with tension T at angle
gamma; the line astern, attached xa = attachment_astern aft of amidships, pulls back with
tension_astern at angle gamma_astern (the trailing ship's terms plus the leading ship's):

  Y_ext =    -T sin(psi + gamma) +    tension_astern sin(psi + gamma_astern)
  N_ext = -xf T sin(psi + gamma) - xa tension_astern sin(psi + gamma_astern)

Each communication step is integrated with classical RK4 in equal substeps no longer than
max_substep, the inputs held over the step.""",
    ),
    "Towline": (
        "The straight towline of length l between the two ships: its angle from the hulls' positions.",
        """\
  sin(gamma) = (y2 + xp2 sin(psi2) - y1 + xp1 sin(psi1)) / length
  gamma      = asin(sin(gamma)), clamped to +-pi/2
  tension    = tension_parameter (constant: the trailing ship's resistance)

The outputs are computed from the current inputs when read (direct feedthrough). A step
with |sin(gamma)| >= 1 (the towline at or past 90 degrees) cannot be completed: doStep returns
fmi2Discard and logs why; the instance stays usable (its outputs, fmi2SetFMUstate, fmi2Terminate).""",
    ),
    "Controller": (
        "The autopilot of the leading ship: full-state feedback on the rudder, saturated.",
        """\
  delta_demand = -(k_psi psi1 + k_v v1 + k_r r1 + k_y y1)
  delta        = delta_demand limited to +-rudder_limit

The outputs are computed from the current inputs when read (direct feedthrough).""",
    ),
}


def instance_of(identifier: str) -> str:
    """The instance name of an FMU in the towing pair (system.PAIR_INSTANCES); a chain's middle hull:
    ``hull2`` (its first instance in a chain of three)."""
    return {fmu: inst for inst, fmu in PAIR_INSTANCES.items()}.get(identifier, "hull2")


def connection_rows(
    connections: Sequence[Connection] = PAIR_CONNECTIONS, instances: Optional[Mapping[str, str]] = None
) -> List[Tuple[str, str, str, str, str]]:
    """(number, from FMU.output, to FMU.input, from instance.output, to instance.input) per connection
    (``instances``: instance -> FMU, the pair's by default)."""
    names = PAIR_INSTANCES if instances is None else instances
    rows = []
    for i, c in enumerate(connections, start=1):
        (si, sv), (ti, tv) = c.source, c.target
        rows.append((str(i), f"{names[si]}.{sv}", f"{names[ti]}.{tv}", f"{si}.{sv}", f"{ti}.{tv}"))
    return rows


def documented_connections(identifier: str) -> List[Tuple[str, str, str]]:
    """(number, from FMU.output, to FMU.input) of the connections an FMU's page lists: the pair's for
    the pair's four FMUs, those of a chain of three (its hull2) for MiddleHull."""
    from towfmu.system import chain_connections, chain_instances

    inst = instance_of(identifier)
    rows = (
        connection_rows(chain_connections(3), chain_instances(3)) if identifier == "MiddleHull" else connection_rows()
    )
    return [(n, src, dst) for n, src, dst, isrc, idst in rows if inst in (isrc.split(".")[0], idst.split(".")[0])]


def connection_table_markdown(connections: Sequence[Connection] = PAIR_CONNECTIONS) -> str:
    """The pair's connections as a Markdown table (docs/interoperability.md holds this text)."""
    lines = [
        "| # | from (FMU.output) | to (FMU.input) | instances in the .ssp |",
        "|---|---|---|---|",
    ]
    for n, src, dst, isrc, idst in connection_rows(connections):
        lines.append(f"| {n} | `{src}` | `{dst}` | `{isrc}` -> `{idst}` |")
    return "\n".join(lines) + "\n"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "\n".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table>\n<tr>{head}</tr>\n{body}\n</table>"


def _default(component, spec) -> str:
    if spec.causality == "output":
        return "calculated"
    return repr(getattr(component, spec.name))  # the shortest text that reads back to the same float


def fmu_documentation(spec: FmuSpec, loader: Loader) -> str:
    """The HTML page documentation/index.html of the FMU spec, for an FMU built with `loader`."""
    component = spec.component()
    summary, equations = MODELS[spec.model_identifier]
    variables = component.variables()
    var_rows = [
        (
            v.name,
            v.causality,
            v.variability,
            v.type,
            v.unit if v.type == "Real" else "",
            _default(component, v),
            v.description,
        )
        for v in variables
    ]
    units = [
        (name, f"{UNIT_MEANINGS[name]} ({' '.join(f'{b}^{e}' for b, e in exps.items()) or 'dimensionless'})")
        for name, exps in UNIT_DEFINITIONS.items()
    ]
    links = documented_connections(spec.model_identifier)
    inst = instance_of(spec.model_identifier)
    where = (
        "In a chain of three ships (a tandem tow) this FMU is the instance <code>hull2</code>, between "
        "<code>towline1</code> ahead and <code>towline2</code> astern (a longer chain has one per middle "
        "ship). Its connections there (the outputs of one step are the inputs of the next):"
        if spec.model_identifier == "MiddleHull"
        else f"In the towing pair this FMU is the instance <code>{html.escape(inst)}</code>. Its connections "
        "to the other three FMUs (the pair has 13; the outputs of one step are the inputs of the next):"
    )
    requirements = (
        "The model runs in CPython 3.10 or later, any version: the Linux binary behind the loader is "
        "towfmu's wrapper built for CPython's stable ABI (Py_LIMITED_API 3.10), and the bundled code is "
        "pure Python for 3.10 and later. Nothing else is needed: the physics is bundled in resources/ with "
        "PythonFMU's runtime, so no package has to be installed. " + host_requirements(loader) + " Linux "
        "x86-64 with glibc 2.17 or later (the manylinux2014 baseline: RHEL 7 and later, Ubuntu 14.04 and "
        "later). The win64 binary is PythonFMU's own: it imports python3.dll (CPython's stable-ABI DLL), "
        "so Windows needs a CPython 3.10 or later whose folder is on PATH, and the Microsoft Visual C++ "
        "2015-2022 runtime (MSVCP140.dll, VCRUNTIME140_1.dll); without them the FMU fails to load, naming "
        "the DLL. towfmu's tests run the Linux binaries only."
    )
    source = (
        "The model is that of the thesis on the directional stability of two ships in close-proximity "
        'towing whose abstract begins "The scope of this thesis is to study the stability of two ships in '
        'close proximity towing" (SLICE leading, Kaimalino towed; equation numbers as there: the trailing '
        "ship's sway and yaw 2, 3, the leading ship's 42, 43, the kinematics 8, 9)."
    )
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(spec.model_identifier)} (towfmu)</title>",
        "<style>body{font-family:sans-serif;max-width:60em;margin:1em auto}"
        "table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 6px;text-align:left}</style>",
        "</head><body>",
        f"<h1>{html.escape(spec.model_identifier)}</h1>",
        f"<p>{html.escape(summary)} One of the four FMI 2.0 co-simulation FMUs of towfmu, the directional "
        "stability of two ships in close-proximity towing.</p>",
        "<h2>What it models</h2>",
        f"<pre>{html.escape(equations)}</pre>",
        "<h2>Variables</h2>",
        _table(["name", "causality", "variability", "type", "unit", "default", "meaning"], var_rows),
        "<h2>Units</h2>",
        "<p>Every variable has the unit its row gives, as the model description declares it: SI (m, s, rad, "
        "N, kg/m3), and 1 for the prime (nondimensional) hydrodynamic coefficients, which L, U and rho scale. "
        "Angles are in radians.</p>",
        _table(["unit", "meaning"], units),
        "<h2>Host requirements</h2>",
        f"<p>{html.escape(requirements)}</p>",
        "<h2>Source</h2>",
        f"<p>{html.escape(source)} Licences: documentation/licenses/ (towfmu, MIT; pythonfmu, MIT).</p>",
        "<h2>Connections</h2>",
        f"<p>{where}</p>",
        _table(["#", "from (FMU.output)", "to (FMU.input)"], links),
        "</body></html>",
        "",
    ]
    return "\n".join(parts)
