"""The FMUs in a host without Python: the ecos command line (issue 14, target 6).

fmus/unstable.ssp, step 0.01, 200 time units (20,000 macro steps), in ecos' own
command line (`ecos simulate --noCsv`, a C++ host calling the FMUs from its worker
threads; with and without --noParallel) against towfmu's master on the same four FMUs
(Jacobi, as ecos). Each figure is the run minus a 10-step run of the same command
(start-up: the interpreter, the imports, the SSP), median of interleaved repeats, as
wall time and as CPU time (user + system of the child: on a shared machine the wall
time also counts other processes' turns), with the system time apart (where
pythonfmu's wrapper made and unmade a thread state per call). Target: ecos within
2x of towfmu's master ("the pair FMU or the SSP").

Hosts: ecos on the SSP, with and without --noParallel, unpinned and pinned to one core
(`taskset -c 0`), and ecos on the pair FMU (fmus/unstable_pair.fmu: the four FMUs in one
container FMU, which calls them from the one host thread that steps it). ecos' worker
threads spin while they wait (TBB); on a machine whose two vCPUs cost each other time
(this project's KVM machine since 2026-12-15: ecospy and libcosim unpinned 5x slower than
pinned, with towfmu's FMUs of before and after alike), the SSP's unpinned figures mostly
measure that, and pinning, or the pair FMU, shows what the FMUs cost.

    python benchmarks/ecos_host_speed.py [--repeats 3] [--before DIR] [--json FILE]

--before DIR: also the FMUs in DIR/fmus (a towfmu checkout, e.g. `git archive
layout-v1`, built there), run with PYTHONPATH=DIR. FMUs with pythonfmu's own binary
(not linked to libpython) need LD_PRELOAD=libpython in a host without Python; this
script sets it for them. See docs/performance-hosts.md.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import sysconfig
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STOP, STEP = 200.0, 0.01


def ecos_binary(tmp: Path) -> Path:
    """ecospy's ecos executable, copied with its executable bit (pip drops it)."""
    import ecospy

    src = Path(ecospy.__file__).parent / "binaries"
    for name in ("ecos", "libecosc.so", "proxyfmu"):
        if (src / name).exists():
            shutil.copy2(src / name, tmp / name)
            os.chmod(tmp / name, 0o755)
    return tmp / "ecos"


def _needs_preload(ssp: Path) -> bool:
    with zipfile.ZipFile(ssp) as z:
        for name in z.namelist():
            if name.endswith(".fmu"):
                import io

                with zipfile.ZipFile(io.BytesIO(z.read(name))) as fmu:
                    try:
                        return not fmu.read("resources/towfmu_wrapper.txt").startswith(b"towfmu native")
                    except KeyError:
                        return True
    return True


def timed(cmd, env) -> tuple[float, float, float]:
    """(wall, cpu, system) seconds of one child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    system = after.ru_stime - before.ru_stime
    return wall, (after.ru_utime - before.ru_utime) + system, system


def _env(ssp: Path, checkout: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(checkout))
    if _needs_preload(ssp):
        env["LD_PRELOAD"] = str(Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY"))
    return env


def check_ecos_runs(ecos: Path, ssp: Path, checkout: Path) -> None:
    """ecos goes on with zeros when an FMU fails to instantiate: check that leading.y moves."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(ecos), "simulate", "--path", str(ssp), "--stepSize", str(STEP), "--stopTime", "1"]
        cmd += ["--parameterSet", "default", "-l", "warn", "--noParallel"]
        subprocess.run(cmd, env=_env(ssp, checkout), cwd=tmp, check=True, capture_output=True)
        lines = next(Path(tmp).glob("*.csv")).read_text().splitlines()
        header = [h.strip() for h in lines[0].split(",")]
        col = next(i for i, h in enumerate(header) if h.startswith("leading::y["))
        values = [float(line.split(",")[col]) for line in lines[1:]]
        if not any(values):
            sys.exit(f"error: ecos ran {ssp} with the FMUs not working (leading::y is all zeros)")


def ecos_run(ecos: Path, ssp: Path, checkout: Path, parallel: bool, pinned: bool = False) -> tuple[float, float, float]:
    """ecos on an SSP (with its parameter set "default") or on one FMU (the pair FMU)."""
    env = _env(ssp, checkout)
    base = (["taskset", "-c", "0"] if pinned else []) + [str(ecos), "simulate", "--path", str(ssp)]
    base += ["--stepSize", str(STEP), "--noCsv", "-l", "warn"]
    base += (["--parameterSet", "default"] if ssp.suffix == ".ssp" else []) + ([] if parallel else ["--noParallel"])
    full = timed(base + ["--stopTime", str(STOP)], env)
    start = timed(base + ["--stopTime", "0.1"], env)  # 10 steps: the start-up (one step can trip ecos)
    return full[0] - start[0], full[1] - start[1], full[2] - start[2]


def master_child() -> None:
    """In a child: towfmu's master, Jacobi, on $TOWFMU_FMU_DIR; print the run's wall and CPU time."""
    from towfmu.master import Execution
    from towfmu.master.algorithms import Jacobi
    from towfmu.scenario import load_scenario
    from towfmu.system import towing_pair

    scenario = load_scenario(ROOT / "scenarios" / "unstable.json")
    with Execution(towing_pair(scenario)) as ex:
        ex.initialize()
        t0, c0, s0 = time.perf_counter(), time.process_time(), resource.getrusage(resource.RUSAGE_SELF).ru_stime
        ex.run(STOP, STEP, Jacobi(), output_every=10)
        system = resource.getrusage(resource.RUSAGE_SELF).ru_stime - s0
        print(json.dumps({"wall": time.perf_counter() - t0, "cpu": time.process_time() - c0, "system": system}))


def master_run(checkout: Path, fmu_dir: Path) -> tuple[float, float, float]:
    env = dict(os.environ, PYTHONPATH=str(checkout), TOWFMU_FMU_DIR=str(fmu_dir))
    out = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), "--master-child"],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=str(checkout),
    ).stdout
    r = json.loads(out.strip().splitlines()[-1])
    return r["wall"], r["cpu"], r["system"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--before", type=Path, help="a towfmu checkout with its FMUs and SSPs built in DIR/fmus")
    parser.add_argument("--master-child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = parser.parse_args()
    if args.master_child:
        master_child()
        return
    from towfmu.fmu.catalog import default_fmu_dir

    sets = {"after": (ROOT, default_fmu_dir())}
    if args.before:
        sets = {"before": (args.before.resolve(), args.before.resolve() / "fmus"), **sets}
    for _, fmu_dir in sets.values():
        if not (fmu_dir / "unstable.ssp").exists():
            sys.exit(f"error: {fmu_dir / 'unstable.ssp'}: missing; run build_fmus.py there first")
    pinning = shutil.which("taskset") is not None
    hosts = ["ecos", "ecos --noParallel"] + (["ecos pinned", "ecos --noParallel pinned"] if pinning else [])
    hosts += ["ecos, pair FMU", "towfmu master (Jacobi)"]
    rows = {(s, w): [] for s in sets for w in hosts}
    with tempfile.TemporaryDirectory() as tmp:
        ecos = ecos_binary(Path(tmp))
        for checkout, fmu_dir in sets.values():
            check_ecos_runs(ecos, fmu_dir / "unstable.ssp", checkout)
        for _ in range(args.repeats):
            for s, (checkout, fmu_dir) in sets.items():
                ssp, pair = fmu_dir / "unstable.ssp", fmu_dir / "unstable_pair.fmu"
                for w in hosts:
                    if w.startswith("towfmu"):
                        rows[(s, w)].append(master_run(checkout, fmu_dir))
                    elif "pair" in w:
                        if pair.exists():
                            rows[(s, w)].append(ecos_run(ecos, pair, checkout, True))
                    else:
                        rows[(s, w)].append(ecos_run(ecos, ssp, checkout, "noParallel" not in w, "pinned" in w))
    steps = int(round(STOP / STEP))
    print(f"unstable.ssp, step {STEP}, {steps} macro steps, start-up subtracted, median of {args.repeats}:")
    print(
        f"    {'FMUs':6s} {'host':24s} {'wall s':>8s} {'us/step':>8s} {'CPU s':>8s} {'us/step':>8s} {'of it sys':>9s}"
    )
    med = {}
    for (s, w), vals in rows.items():
        if not vals:  # no pair FMU in that checkout
            continue
        wall, cpu, system = (statistics.median(v[i] for v in vals) for i in range(3))
        med[(s, w)] = (wall, cpu)
        print(
            f"    {s:6s} {w:24s} {wall:8.3f} {wall / steps * 1e6:8.1f} {cpu:8.3f} {cpu / steps * 1e6:8.1f} "
            f"{system:8.3f}s"
        )
    ratios = {}
    for s in sets:
        m = med[(s, "towfmu master (Jacobi)")]
        for w in hosts[:-1]:
            if (s, w) not in med:
                continue
            e = med[(s, w)]
            ratios[f"{s}: {w}"] = {"wall": e[0] / m[0], "cpu": e[1] / m[1]}
            print(f"    {s:6s} {w:24s}/ master: wall {e[0] / m[0]:5.2f}x, CPU {e[1] / m[1]:5.2f}x   (target <= 2x)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({
            "benchmark": "ecos_host_speed", "steps": steps, "repeats": args.repeats,
            "load_average": os.getloadavg()[0],
            "median": {f"{s}: {w}": {"wall": v[0], "cpu": v[1]} for (s, w), v in med.items()},
            "ratios": ratios,
        }, indent=1))  # fmt: skip


if __name__ == "__main__":
    main()
