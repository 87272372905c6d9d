"""towfmu: directional stability of two ships in close-proximity towing, as FMI co-simulation.

Where things live:
- physics/      ship data and the nonlinear equations (one source, bundled into the FMUs)
- fmu_sources/  the four pythonfmu FMU scripts; build.py turns them into fmus/*.fmu
- system.py     the coupled system (instances, connections, parameters) as data
- master/       the co-simulation master on fmpy (algorithms, observers)
- cosim.py      one call from a scenario to a simulation result
- reference.py  the monolithic solve_ivp solution of the same equations
- linear/       the closed-form linear model (independent check), gains, eigen-analysis
- scenario.py, run.py  the scenario format and the command line
"""

__version__ = "0.1.0"
