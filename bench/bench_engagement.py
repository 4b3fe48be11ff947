"""Speed of an engagement, as ratios against a reference run in the same process.

The reference is one take-up of the reference vehicle with material ``paper-mu043-n008``,
the normal driver (linear 5 s release, throttle 0.18 ramped over 1 s), ``SimulationSettings``
(6 s, rtol 1e-7, atol 1e-8) with the reference solver. Every other row is timed the same way
(best of N) and printed as ``time / reference time``, so the table compares like with like
on whatever machine runs it; the ``fast:`` rows are the same cases with the fast solver.
The tolerance rows (reference solver) also give the accuracy-vs-cost table. Then: the fast
solver's cold and warm first calls, its agreement with the reference on issue 8's set
(bench/agreement.py), the cost of each stage of one run, a 1,000-run campaign through
``clutch-judder run --jobs 2`` (bench/big_campaign.py) and the simulation and scoring of
those runs alone. The last line is the machine-readable summary:

    speedup=<x> amplitude_dev_pct=<p> freq_dev_hz=<f> lockup_dev_ms=<m> campaign_1000_s=<s> peak_rss_mb=<m>

    python bench/bench_engagement.py            # everything (~15 min here)
    python bench/bench_engagement.py --quick    # < 10 min: no tolerance rows, fewer
                                                # repeats; the whole 1,000-run campaign
    python bench/bench_engagement.py --repeats 5 --dump /tmp/scores.json
    python bench/bench_engagement.py --quick --compare /tmp/scores.json

``--dump`` writes every row's scores and solver counts as JSON; ``--compare`` checks the
scores of the rows in common against such a file (speed-ups must not change answers).
Timing is never a test: nothing here asserts a speed.
"""

from __future__ import annotations

import argparse
import json
import os
import math
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path

import agreement
import big_campaign as big
from threadpoolctl import threadpool_limits

from clutch_judder.campaign.expand import load_campaign
from clutch_judder.campaign.spec import RunSpec
from clutch_judder.materials.toml_file import load_material
from clutch_judder.model.driveline import N_STATES
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.vehicle import load_vehicle, read_vehicle_text
from clutch_judder.run.pipeline import execute_run, run_campaign, score_engagement
from clutch_judder.settings import ScoringSettings, Thresholds
from clutch_judder.simulation.engagement import SimulationSettings, simulate

REPO = Path(__file__).resolve().parents[1]
MATERIALS_DIR = REPO / "materials"
CAMPAIGN_FILE = REPO / "campaigns" / "centea-1999.toml"

REFERENCE_MATERIAL = "paper-mu043-n008"
NORMAL = DriverProfile(pedal_release_s=5.0, throttle=0.18, throttle_ramp_s=1.0)
HASTY = replace(NORMAL, name="hasty", shape="hasty", pedal_release_s=1.5)
HALF_SPEED = replace(NORMAL, name="half-speed", pedal_release_s=10.0)
DEFAULTS = SimulationSettings(solver="reference")
TIGHTEST_RTOL = 1e-9
# atol follows rtol at the default ratio (atol = rtol / 10), so each row tightens both.
ATOL_PER_RTOL = DEFAULTS.atol / DEFAULTS.rtol
HEADLINE = ("amplitude_m_s2", "dominant_frequency_hz", "lockup_time_s")
# lockup_time_s is the score (on the output grid); lockup_event_s the located switch instant.
COMPARED = HEADLINE + ("lockup_event_s", "takeup_start_s", "peak_clamp_load_n",
                       "slip_energy_j", "gearbox_amplitude_rpm", "relative_residual")
COMPARE_RTOL = 1e-5
FAST_REPEATS = 20          # fast runs are short: more of them for a stable median
# The whole 1,000-run campaign even with --quick: it takes well under a minute here now, and
# scaling a smaller one by its run count multiplied the fixed start-up and report costs.
QUICK_CAMPAIGN_RUNS = 1000


@dataclass(frozen=True)
class Case:
    """One timed engagement."""

    label: str
    material_id: str = REFERENCE_MATERIAL
    driver: DriverProfile = NORMAL
    settings: SimulationSettings = DEFAULTS
    tolerance_row: bool = False

    def fast(self) -> "Case":
        """The same case with the fast solver (which has no tolerance rows)."""
        return replace(self, label=f"fast: {self.label}", tolerance_row=False,
                       settings=replace(self.settings, solver="fast"))


@dataclass
class Result:
    """Timing, solver counts and scores of one case."""

    label: str
    best_s: float
    stats: dict
    cpu_s: float = math.nan
    scores: dict = field(default_factory=dict)
    rtol: float = math.nan
    tolerance_row: bool = False
    times_s: list = field(default_factory=list)

    @property
    def median_s(self) -> float:
        return statistics.median(self.times_s) if self.times_s else self.best_s


def tolerance_settings(rtol: float) -> SimulationSettings:
    return replace(DEFAULTS, rtol=rtol, atol=rtol * ATOL_PER_RTOL)


def cases(quick: bool) -> list[Case]:
    """The reference first, then the rows of the table."""
    ref = Case("reference (n008, 5 s, rtol 1e-7)", tolerance_row=True)
    tol = {r: Case(f"rtol {r:.0e}", settings=tolerance_settings(r), tolerance_row=True)
           for r in (1e-5, 1e-6, 1e-8, TIGHTEST_RTOL)}
    hasty = Case("hasty 1.5 s release", driver=HASTY)
    if quick:
        return [ref, hasty, ref.fast(), hasty.fast()]
    others = [Case("flat material", material_id="paper-mu043-flat"),
              Case("n016 material (stick-slip)", material_id="paper-mu043-n016"),
              hasty,
              Case("half-speed 10 s release", driver=HALF_SPEED,
                   settings=replace(DEFAULTS, duration_s=11.0))]
    return [ref, *tol.values(), *others, ref.fast(), *(c.fast() for c in others)]


def run_case(case: Case, vehicle, repeats: int) -> Result:
    """Best wall time of ``repeats`` simulations, with the scores of the last one."""
    material = load_material(MATERIALS_DIR / f"{case.material_id}.toml")
    curve = material.curve()
    best = best_cpu = math.inf
    if case.settings.solver == "fast":
        simulate(vehicle, curve, case.driver, case.settings)  # load the compiled code first
        repeats = max(repeats, FAST_REPEATS)
    times = []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        eng = simulate(vehicle, curve, case.driver, case.settings)
        times.append(time.perf_counter() - start)
        best = min(best, times[-1])
        best_cpu = min(best_cpu, time.process_time() - start_cpu)
    spec = RunSpec(run_id=f"bench__{case.material_id}", campaign="bench", material=material,
                   driver=case.driver, variant="base", vehicle_source="reference",
                   vehicle_text=read_vehicle_text("reference"), vehicle_overrides=(),
                   simulation=case.settings, scoring=ScoringSettings(),
                   thresholds=Thresholds())
    scores = score_engagement(eng, spec)
    scores["relative_residual"] = eng.energy_j["relative_residual"]
    scores["lockup_event_s"] = eng.final_lock_s
    scores = {k: float(scores[k]) for k in COMPARED}
    return Result(case.label, best, eng.solver_stats.as_dict(), best_cpu, scores,
                  case.settings.rtol, case.tolerance_row, times)


def run_campaign_case(jobs: int, repeats: int) -> Result:
    """Best wall time of the centea-1999 campaign (no report) into a temporary archive."""
    campaign = load_campaign(CAMPAIGN_FILE)
    best = math.inf
    for _ in range(repeats):
        with tempfile.TemporaryDirectory(prefix="bench-campaign-") as tmp:
            start = time.perf_counter()
            result = run_campaign(campaign, out_root=Path(tmp), jobs=jobs)
            best = min(best, time.perf_counter() - start)
        if result.n_failed:
            raise SystemExit(f"campaign: {result.n_failed} runs failed")
    stats = {"n_runs": len(campaign.runs)}
    return Result(f"campaign centea-1999, jobs {jobs} ({len(campaign.runs)} runs)", best, stats)


def _fmt(value: float, spec: str) -> str:
    width = int(spec.split(".")[0] or 0)
    return f"{'nan':>{width}s}" if not math.isfinite(value) else format(value, spec)


def print_speed_table(results: list[Result], reference_s: float) -> None:
    print(f"\n{'case':44s} {'seconds':>8s} {'ratio':>6s} {'cpu s':>6s} {'steps':>7s} {'rhs':>7s} "
          f"{'jac':>5s} {'jac rhs':>7s} {'lu':>6s} {'events':>6s}")
    for r in results:
        s = r.stats
        # n_rhs_jac: counted since the grouped Jacobian; before, about N_STATES + 6 per jac
        jac_rhs = s.get("n_rhs_jac", -1)
        counts = (f"{s['n_steps']:7d} {s['n_rhs']:7d} {s['n_jac']:5d} {jac_rhs:7d} "
                  f"{s['n_lu']:6d} {s['n_events']:6d}") if "n_steps" in s else ""
        print(f"{r.label:44s} {r.best_s:8.2f} {r.best_s / reference_s:6.2f} "
              f"{_fmt(r.cpu_s, '6.2f')} {counts}")
    print(f"(seconds: wall, best of N; cpu s: this process's CPU time; rhs: the solver's RHS "
          f"calls; jac: Jacobians; jac rhs: RHS calls spent on them, -1 = not counted: scipy's "
          f"dense differencing, ~{N_STATES} + 6 per Jacobian)")


def print_accuracy_table(results: list[Result]) -> None:
    """Each tolerance row's headline scores and their change against the tightest row."""
    rows = sorted((r for r in results if r.tolerance_row), key=lambda r: -r.rtol)
    tight = [r for r in rows if r.rtol == TIGHTEST_RTOL]
    if not tight:
        return
    ref = tight[0].scores
    print(f"\naccuracy vs cost, against rtol {TIGHTEST_RTOL:.0e} (atol = rtol x {ATOL_PER_RTOL:g}); "
          "lock-up: the score (output grid) and the located event")
    print(f"{'rtol':>6s} {'seconds':>8s} {'amplitude m/s2':>15s} {'d_amp rel':>10s} "
          f"{'freq Hz':>8s} {'d_freq Hz':>10s} {'lock-up s':>9s} {'d_lock ms':>10s} "
          f"{'d_event ms':>10s} {'energy res':>10s}")
    for r in rows:
        s = r.scores
        d_amp = (s["amplitude_m_s2"] - ref["amplitude_m_s2"]) / abs(ref["amplitude_m_s2"])
        d_f = s["dominant_frequency_hz"] - ref["dominant_frequency_hz"]
        d_lock = (s["lockup_time_s"] - ref["lockup_time_s"]) * 1e3
        d_event = (s["lockup_event_s"] - ref["lockup_event_s"]) * 1e3
        print(f"{r.rtol:6.0e} {r.best_s:8.2f} {s['amplitude_m_s2']:15.6f} {_fmt(d_amp, '10.2e')} "
              f"{_fmt(s['dominant_frequency_hz'], '8.4f')} {_fmt(d_f, '10.2e')} "
              f"{_fmt(s['lockup_time_s'], '9.4f')} {_fmt(d_lock, '10.2e')} "
              f"{_fmt(d_event, '10.2e')} {s['relative_residual']:10.1e}")


def _relative_change(new: float, old: float) -> float:
    if math.isnan(new) and math.isnan(old):
        return 0.0
    return abs(new - old) / max(abs(old), 1e-300)


def compare(results: list[Result], path: Path) -> bool:
    """Print the largest relative score change of each row against a dump; True if all pass."""
    saved = {row["label"]: row for row in json.loads(path.read_text())}
    ok = True
    print(f"\nscores against {path} (limit {COMPARE_RTOL:g} relative; energy residual < 1e-6):")
    for r in results:
        if r.label not in saved or not r.scores:
            continue
        old = saved[r.label]["scores"]
        worst = max((k for k in COMPARED if k != "relative_residual"),
                    key=lambda k: _relative_change(r.scores[k], old[k]))
        change = _relative_change(r.scores[worst], old[worst])
        good = change <= COMPARE_RTOL and abs(r.scores["relative_residual"]) < 1e-6
        ok &= good
        print(f"  {r.label:44s} worst {worst:24s} {change:9.2e} "
              f"residual {r.scores['relative_residual']:8.1e} {'ok' if good else 'CHANGED'}")
    return ok


COLD_SNIPPET = """
import time
start = time.perf_counter()
from clutch_judder.simulation.engagement import SimulationSettings, simulate
from clutch_judder.materials.toml_file import load_material
from clutch_judder.model.driver import DriverProfile
from clutch_judder.model.vehicle import load_vehicle, read_vehicle_text
vehicle = load_vehicle("reference")
curve = load_material({path!r}).curve()
driver = DriverProfile(pedal_release_s=5.0, throttle=0.18, throttle_ramp_s=1.0)
imported = time.perf_counter()
simulate(vehicle, curve, driver, SimulationSettings(solver="fast"))
first = time.perf_counter()
simulate(vehicle, curve, driver, SimulationSettings(solver="fast"))
print(imported - start, first - imported, time.perf_counter() - first)
"""


def cold_and_warm_calls() -> dict[str, tuple[float, float, float]]:
    """(import s, first call s, second call s) in a new process, without and with the cache."""
    out = {}
    code = COLD_SNIPPET.format(path=str(MATERIALS_DIR / f"{REFERENCE_MATERIAL}.toml"))
    with tempfile.TemporaryDirectory(prefix="bench-numba-") as empty:
        for label, extra in (("cold (empty compile cache)", {"NUMBA_CACHE_DIR": empty}),
                             ("warm (compile cache on disk)", {})):
            env = {**os.environ, "PYTHONPATH": str(REPO / "src"), **extra}
            done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                  text=True, check=True)
            out[label] = tuple(float(v) for v in done.stdout.split())
    return out


def print_cold_and_warm(calls: dict) -> None:
    print("\nfast solver in a new process: import, first engagement (compile or cache load), "
          "second engagement [s]")
    for label, (imp, first, second) in calls.items():
        print(f"  {label:30s} import {imp:6.2f}  first {first:7.2f}  second {second:7.3f}")


def print_agreement(devs: list) -> dict[str, float]:
    """The per-run deviations and their worst values (which the summary line reports)."""
    print(f"\nagreement, fast vs reference ({len(devs)} runs: bench/agreement.py)")
    print(f"{'run':44s} {'amp %':>8s} {'freq Hz':>9s} {'lock ms':>8s} {'growth %':>9s} "
          f"{'verdict':>7s} {'energy res':>10s} {'ref s':>6s} {'fast s':>6s}")
    for d in devs:
        print(f"{d.run_id:44s} {d.amplitude_pct:8.4f} {d.frequency_hz:9.2e} {d.lockup_ms:8.3f} "
              f"{d.growth_pct:9.4f} {'same' if d.same_verdict else 'DIFF':>7s} "
              f"{d.fast_residual:10.1e} {d.reference_s:6.2f} {d.fast_s:6.3f}")
    worst = {"amplitude_pct": max(d.amplitude_pct for d in devs),
             "frequency_hz": max(d.frequency_hz for d in devs),
             "lockup_ms": max(d.lockup_ms for d in devs),
             "growth_pct": max(d.growth_pct for d in devs),
             "residual": max(abs(d.fast_residual) for d in devs),
             "verdicts_differ": sum(not d.same_verdict for d in devs)}
    print(f"worst: amplitude {worst['amplitude_pct']:.4f} % (target 1 %), frequency "
          f"{worst['frequency_hz']:.2e} Hz (0.05), lock-up {worst['lockup_ms']:.3f} ms (1), "
          f"growth {worst['growth_pct']:.4f} % (5), energy residual {worst['residual']:.1e} "
          f"(1e-3), verdicts differing {worst['verdicts_differ']}")
    return worst


def print_stages(costs: dict[str, float]) -> None:
    print("\ncost of one run's stages (fast solver, paper-mu043-n008 normal, best of 5) [ms]")
    for name, seconds in costs.items():
        print(f"  {name:30s} {seconds * 1e3:8.2f}")
    print(f"  {'sum':30s} {sum(costs.values()) * 1e3:8.2f}")


def _record_only(spec):
    return execute_run(spec)[0]


def simulation_and_scoring(specs, jobs: int) -> float:
    """Wall time [s] of execute_run (simulate + score) over ``specs`` in ``jobs`` processes."""
    start = time.perf_counter()
    with ProcessPoolExecutor(jobs) as pool:
        records = list(pool.map(_record_only, specs, chunksize=8))
    wall = time.perf_counter() - start
    failed = [r["run_id"] for r in records if r["status"] != "ok"]
    if failed:
        raise SystemExit(f"simulation+scoring: {len(failed)} runs failed, e.g. {failed[0]}")
    return wall


def big_campaign(quick: bool, jobs: int = 2) -> dict[str, float]:
    """The generated campaign through the CLI (``QUICK_CAMPAIGN_RUNS`` with --quick; a time
    of fewer runs is scaled to 1000)."""
    n_runs = QUICK_CAMPAIGN_RUNS if quick else 1000
    with tempfile.TemporaryDirectory(prefix="bench-1000-") as tmp:
        path = Path(tmp) / "bench-1000.toml"
        path.write_text(big.campaign_text(n_runs), encoding="utf-8")
        specs = load_campaign(path).runs
        wall, rss_mb, code = big.run_timed(path, Path(tmp) / "out", jobs)
        if code:
            raise SystemExit(f"campaign run exited {code}")
        sim_score = simulation_and_scoring(specs, jobs)
    scale = 1000.0 / len(specs)
    print(f"\n{len(specs)}-run campaign (bench/big_campaign.py), clutch-judder run --jobs {jobs}: "
          f"{wall:.1f} s wall, peak RSS of the process tree {rss_mb:.0f} MB"
          + (f"; scaled to 1000 runs: {wall * scale:.1f} s (start-up and report scaled too)"
             if scale != 1.0 else ""))
    print(f"simulation + scoring alone (pipeline.execute_run in {jobs} processes, no archive): "
          f"{sim_score:.1f} s for {len(specs)} runs"
          + (f", {sim_score * scale:.1f} s per 1000" if scale != 1.0 else ""))
    return {"campaign_1000_s": wall * scale, "peak_rss_mb": rss_mb,
            "sim_score_1000_s": sim_score * scale}


# The summary's campaign fields when --no-campaign skips the 1,000-run campaign.
NO_CAMPAIGN = {"campaign_1000_s": math.nan, "peak_rss_mb": math.nan}


def summary_line(speedup: float, worst: dict, campaign: dict) -> str:
    return (f"speedup={speedup:.1f} amplitude_dev_pct={worst['amplitude_pct']:.4f} "
            f"freq_dev_hz={worst['frequency_hz']:.2e} lockup_dev_ms={worst['lockup_ms']:.3f} "
            f"campaign_1000_s={campaign['campaign_1000_s']:.1f} "
            f"peak_rss_mb={campaign['peak_rss_mb']:.0f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a subset that runs in < 10 min")
    parser.add_argument("--repeats", type=int, default=None,
                        help="best of N per engagement (default 3; 2 with --quick; fast rows "
                             f"at least {FAST_REPEATS})")
    parser.add_argument("--campaign-repeats", type=int, default=1,
                        help="best of N per campaign row (default 1)")
    parser.add_argument("--no-campaign", action="store_true",
                        help="skip the campaign rows and the 1,000-run campaign (its summary "
                             "fields print nan)")
    parser.add_argument("--dump", type=Path, help="write every row's scores as JSON here")
    parser.add_argument("--compare", type=Path, help="compare scores with such a JSON file")
    args = parser.parse_args(argv)
    repeats = args.repeats or (2 if args.quick else 3)
    vehicle = load_vehicle("reference")
    results = []
    with threadpool_limits(limits=1):
        for case in cases(args.quick):
            results.append(run_case(case, vehicle, repeats))
            print(f"  {case.label}: {results[-1].best_s:.2f} s", file=sys.stderr, flush=True)
        # Time the reference again at the end, so that a burst of load on a shared machine
        # at the start does not skew every ratio: its time is the best of both batches.
        again = run_case(cases(args.quick)[0], vehicle, repeats)
        results[0].best_s = min(results[0].best_s, again.best_s)
        results[0].cpu_s = min(results[0].cpu_s, again.cpu_s)
        results[0].times_s += again.times_s
        calls = cold_and_warm_calls()
        devs = []
        for spec in agreement.agreement_specs():
            devs.append(agreement.compare_run(spec))
            print(f"  agreement {spec.run_id}", file=sys.stderr, flush=True)
        costs = agreement.stage_costs(load_campaign(CAMPAIGN_FILE).runs[6])
    fast_ref = next(r for r in results if r.label == cases(args.quick)[0].fast().label)
    speedup = results[0].median_s / fast_ref.median_s
    if not (args.quick or args.no_campaign):
        for jobs in (1, 2):
            results.append(run_campaign_case(jobs, args.campaign_repeats))
            print(f"  {results[-1].label}: {results[-1].best_s:.2f} s", file=sys.stderr,
                  flush=True)
    print(f"best of {repeats} per engagement (the reference: of {2 * repeats}, first and last); "
          "ratio = wall time / reference wall time")
    print_speed_table(results, results[0].best_s)
    print_accuracy_table(results)
    print(f"\nspeedup (median reference / median fast, {REFERENCE_MATERIAL} normal): "
          f"{results[0].median_s:.3f} s / {fast_ref.median_s * 1e3:.2f} ms = {speedup:.1f}x")
    print_cold_and_warm(calls)
    worst = print_agreement(devs)
    print_stages(costs)
    campaign = NO_CAMPAIGN if args.no_campaign else big_campaign(args.quick)
    status = 0
    if args.dump:
        args.dump.write_text(json.dumps([r.__dict__ for r in results], indent=1))
    if args.compare:
        status = 0 if compare(results, args.compare) else 1
    print(summary_line(speedup, worst, campaign))
    return status


if __name__ == "__main__":
    raise SystemExit(main())
