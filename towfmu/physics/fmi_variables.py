"""Register a component's VariableSpecs with pythonfmu (used only inside the FMUs).

This is the one module of the bundled package that imports pythonfmu; the
rest of towfmu never imports it.
"""

from __future__ import annotations

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Variability, Real

_CAUSALITY = {
    "parameter": Fmi2Causality.parameter,
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
}
_VARIABILITY = {
    "fixed": Fmi2Variability.fixed,
    "tunable": Fmi2Variability.tunable,
    "continuous": Fmi2Variability.continuous,
    "discrete": Fmi2Variability.discrete,
}
_TYPES = {"Real": Real, "Boolean": Boolean}


def register_component(slave, component) -> None:
    """Expose every variable of `component` on the pythonfmu slave, with a
    getter and (for parameters and inputs) a setter on the component."""
    slave.variable_specs = component.variables()
    for spec in slave.variable_specs:
        kwargs = {
            "causality": _CAUSALITY[spec.causality],
            "variability": _VARIABILITY[spec.variability],
            "description": spec.description,
            "getter": (lambda n=spec.name: getattr(component, n)),
        }
        if spec.causality == "output":
            kwargs["initial"] = Fmi2Initial.exact if not spec.depends_on else Fmi2Initial.calculated
        else:
            kwargs["setter"] = lambda value, n=spec.name: setattr(component, n, value)
        slave.register_variable(_TYPES[spec.type](spec.name, **kwargs))
