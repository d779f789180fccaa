"""examples/tuner_benchmark.py on the analytic stand-in: its peers, the robust objective,
resuming, the table's numbers and the sitting's estimate (no walk)."""

import functools
import json
import math
import os
import subprocess
import sys

import pytest

from rwalk_drake.experiment.evaluation import EvaluationRequest
from rwalk_drake.experiment.scenarios import load_experiment
from rwalk_drake.tuning.disturbances import disturbance_plan
from rwalk_drake.tuning.errors import TuningError
from rwalk_drake.tuning.executors import InlineExecutor
from rwalk_drake.tuning.journal import LOG_NAME, append_record, read_log
from rwalk_drake.tuning.seeds import tuning_seeds
from tests.support.examples import load_example
from tests.support.paths import ROOT

SCRIPT = ROOT / "examples" / "tuner_benchmark.py"


tb = load_example("tuner_benchmark")


def _args(work, *options):
    args = tb._parse(["--evaluator", "valley", "--work", str(work), *options])
    args.experiment = load_experiment(None)
    return args


def _pool():
    return tb.MemoExecutor(InlineExecutor())


@pytest.mark.parametrize(
    "method", ["random_log", "optuna_tpe_log", "optuna_gp_log", "optuna_cmaes_log"]
)
def test_a_log_space_peer_proposes_points_in_the_bounds_that_map_back_to_w_exactly(
    tmp_path, method
):
    args = _args(tmp_path, "--calls", "20")
    config = tb.method_config("push_friction", 3, args, search_space="log")
    points = tb.proposer(method, config)
    top = math.log10(1001.0)
    weights = []
    for _ in range(10):
        batch = points.ask(2)
        costs = [
            tb.valley(EvaluationRequest(dict(zip(("beta", "gamma"), w, strict=True))))
            for w in batch
        ]
        points.tell(batch, [c["cost"] for c in costs])
        weights += batch
    assert weights[0] == [1000.0, 1000.0]
    assert len(points.asked) == len(weights) == 20
    for u, w in zip(points.asked, weights, strict=True):
        for ui, wi in zip(u, w, strict=True):
            assert 0.0 <= ui <= top
            assert wi == min(max(10.0**ui - 1.0, 0.0), 1000.0)  # bit for bit
            assert math.log10(1.0 + wi) == pytest.approx(ui, abs=1e-12)
    # In u, two thirds of [0, 1000] lies below w = 100 (a tenth in w).
    below = sum(wi < 100.0 for w in weights for wi in w)
    assert below > 0.3 * 2 * len(weights)


def _interrupted(at):
    """The valley, raising at its ``at``-th rollout (the run stops there); under the
    valley's name, so that the tuner's fingerprint takes the resumed run for the same."""
    rollouts = []

    @functools.wraps(tb.valley)
    def evaluator(request):
        rollouts.append(request)
        if len(rollouts) == at:
            raise RuntimeError("stopped")
        return tb.valley(request)

    return evaluator


def _points_and_costs(journal):
    records = sorted(read_log(journal, ("beta", "gamma")), key=lambda r: r["call"])
    return [(r["call"], r["batch"], r["beta"], r["gamma"], r["cost"]) for r in records]


#: Calls of the resume test per method: the GP's run goes past its 10 random startup
#: trials, so that its resumed fits are checked too.
RESUME_CALLS = {"optuna_gp_log": 13}


SEEDED = ["tuner", "random_log", "optuna_tpe_log", "optuna_gp_log", "optuna_cmaes_log"]


@pytest.mark.parametrize("method", [*SEEDED, "random", "optuna"])
def test_a_seeded_method_proposes_the_same_points_after_a_resume(tmp_path, method):
    calls = RESUME_CALLS.get(method, 9)
    whole = _args(tmp_path / "whole", "--calls", str(calls), "--disturbances", "2")
    cut = _args(tmp_path / "cut", "--calls", str(calls), "--disturbances", "2")
    run = tb._run_tuner if method == "tuner" else tb.run_peer
    run("push_friction", method, 1, whole, _pool(), tb.valley)
    # Stopped at the first rollout of call ``calls - 3`` (K = 2): the calls before it are logged.
    kept = calls - 4
    with pytest.raises(TuningError, match="stopped"):
        run("push_friction", method, 1, cut, _pool(), _interrupted(2 * kept + 1))
    journal = tb._folder(cut, "push_friction", method, 1) / LOG_NAME
    assert sorted(r["call"] for r in read_log(journal, ("beta", "gamma"))) == list(
        range(1, kept + 1)
    )
    records = run("push_friction", method, 1, cut, _pool(), tb.valley)
    assert [r["call"] for r in records] == list(range(1, calls + 1))
    expected = _points_and_costs(tb._folder(whole, "push_friction", method, 1) / LOG_NAME)
    assert _points_and_costs(journal) == expected
    assert len({(b, g) for _, _, b, g, _ in expected}) > 5  # not one point over again


def _valley_score(weights, plan, template):
    """A call's score computed here: the mean over the K disturbances of the valley."""
    costs = [tb.valley(template.request(weights, d))["cost"] for d in plan]
    return sum(costs) / len(costs)


def test_every_method_runs_on_the_stand_in_from_the_upper_corner_and_resumes(tmp_path):
    argv = [sys.executable, str(SCRIPT), "--calls", "4", "--seeds", "1", "--disturbances", "2"]
    argv += ["--cases", "push_friction", "--evaluator", "valley", "--out", str(tmp_path)]
    argv += ["--work", str(tmp_path / "work")]
    path = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    outputs = []
    for _ in range(2):  # the second run finds everything in the journals
        proc = subprocess.run(
            argv, capture_output=True, text=True, check=False, timeout=300,
            env={**os.environ, "PYTHONPATH": path},
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        outputs.append(proc.stdout)
        data = json.loads((tmp_path / "tuner_benchmark_valley.json").read_text())
    assert "about 0 rollouts" in outputs[1]
    assert set(data["push_friction"]["methods"]) == set(tb.METHODS)
    seeds = tuning_seeds(0, 2)
    config = tb.method_config("push_friction", 0, _args(tmp_path, "--disturbances", "2"))
    template = tb.RequestTemplate.of_tuning(config, load_experiment(None))
    for method in tb.METHODS:
        journal = tmp_path / "work" / "push_friction" / method / "seed0" / LOG_NAME
        records = sorted(read_log(journal, ("beta", "gamma")), key=lambda r: r["call"])
        assert len(records) == (25 if method == "grid" else 4)
        assert (records[0]["beta"], records[0]["gamma"]) == (1000.0, 1000.0)
        for r in records:  # the same K disturbances for every method (common random numbers)
            assert [e["seed"] for e in r["disturbances"]] == seeds
    grid = tmp_path / "work" / "push_friction" / "grid" / "seed0" / LOG_NAME
    weights = [{"alpha": 1.0, "beta": r["beta"], "gamma": r["gamma"]} for r in read_log(grid, ())]
    best = min(_valley_score(w, disturbance_plan(config), template) for w in weights)
    assert data["push_friction"]["methods"]["grid"]["best_after"]["25"] == [pytest.approx(best)]
    page = (tmp_path / "tuner_benchmark_valley.md").read_text()
    assert "| optuna_gp_log |" in page and "plant step" in page
    assert (tmp_path / "tuner_benchmark_valley.png").stat().st_size > 1000


def test_the_stand_in_depends_on_the_disturbances_it_is_scored_on():
    weights = {"alpha": 1.0, "beta": 5.0, "gamma": 5.0}
    nominal = tb.valley(EvaluationRequest(weights))["cost"]
    assert nominal == 5.0
    drawn = [tb.valley(EvaluationRequest(weights, seed=s, randomised=True))["cost"] for s in (1, 2)]
    assert drawn[0] != drawn[1] and min(drawn) > nominal
    assert tb.valley(EvaluationRequest(weights, seed=1, randomised=True))["cost"] == drawn[0]


def _journal(work, method, seed, costs, fell=()):
    folder = work / "push_friction" / method / f"seed{seed}"
    folder.mkdir(parents=True)
    for call, cost in enumerate(costs, start=1):
        record = {"call": call, "batch": (call - 1) // 2, "batch_size": 2, "beta": 1.0}
        append_record(
            folder / LOG_NAME, {**record, "gamma": 2.0, "cost": cost, "fell": call in fell}
        )


def test_the_table_on_a_hand_made_journal(tmp_path):
    _journal(
        tmp_path, "tuner", 0, [50, 40, 30, 30, 30, 30, 30, 30, 30, 20, 20, 10.4], fell=(1, 2, 3)
    )
    _journal(tmp_path, "tuner", 1, [60, 9] + [30] * 10, fell=(1, 5, 6))
    _journal(tmp_path, "random_log", 0, [50, 10] + [50] * 10)
    _journal(tmp_path, "random_log", 1, [60] * 12, fell=tuple(range(1, 13)))
    _journal(tmp_path, "grid", 0, [15] * 25, fell=(1,))
    _journal(tmp_path, "grid", 1, [8] + [20] * 24)
    args = _args(tmp_path, "--calls", "12", "--seeds", "2", "--cases", "push_friction")
    args.disturbances = 1  # the hand-made calls record no disturbances
    runs = tb.read_runs(args, ["tuner", "random_log", "grid"])
    summary = tb.summarise(runs["push_friction"], 12)
    assert summary["best_reference"] == [10.0, 8.0]
    tuner, random_log, grid = (summary["methods"][m] for m in ("tuner", "random_log", "grid"))
    assert tuner["best_after"] == {"10": [20.0, 9.0], "12": [10.4, 9.0]}
    assert tuner["calls_to_within_5pct"] == [12, None]  # 10.4 <= 10.5; 9 > 8.4
    assert tuner["fell_share"] == 6 / 24
    assert random_log["best_after"]["12"] == [10.0, 60.0]
    assert random_log["calls_to_within_5pct"] == [2, None]
    assert random_log["fell_share"] == 0.5
    assert grid["best_after"] == {"25": [15.0, 8.0]} and grid["fell_share"] == 1 / 50
    assert "calls_to_within_5pct" not in grid
    table = tb._table("push_friction", summary, args)
    assert "| tuner | 14.5 [9, 20] | 9.7 [9, 10.4] | never [12, never] | 25 % |" in table
    assert "| random_log | 35 [10, 60] | 35 [10, 60] | never [2, never] | 50 % |" in table
    assert "| grid (25 points) | — | 11.5 [8, 15] (all 25) | — | 2 % |" in table
    verdict = "After 12 calls the tuner's median best J, 9.7, is below random_log (35), below grid"
    assert f"{verdict} (11.5)." in table


def test_the_estimate_counts_the_calls_not_logged_and_the_first_point_once(tmp_path):
    args = _args(tmp_path, "--calls", "10", "--seeds", "2", "--disturbances", "3")
    args.cases = ["push_friction"]
    # Per seed: 10 + 10 + 25 calls, the common first point evaluated once: 43.
    walks = 2 * 43 * 3
    assert tb.estimate(args, ["tuner", "random", "grid"]) == (walks, walks * tb.WALK_WALL_S / 2)
    _journal(tmp_path, "random", 0, [5.0] * 4)
    # Seed 0: 10 + 6 + 25 calls, the first point once more for the tuner and the grid.
    assert tb.estimate(args, ["tuner", "random", "grid"])[0] == (40 + 43) * 3


@pytest.mark.parametrize("change", [("--disturbances", "3"), ("--duration", "4")])
def test_a_peer_refuses_a_journal_scored_on_another_objective(tmp_path, change):
    tb.run_peer("friction", "random_log", 0, _args(tmp_path, "--calls", "3"), _pool(), tb.valley)
    other = _args(tmp_path, "--calls", "3", *change)
    with pytest.raises(SystemExit, match="other disturbances or another duration"):
        tb.run_peer("friction", "random_log", 0, other, _pool(), tb.valley)


def test_report_only_writes_a_partial_page_from_the_complete_runs_alone(tmp_path, monkeypatch):
    _journal(tmp_path, "tuner", 0, [50, 40] + [30] * 9 + [10])
    _journal(tmp_path, "tuner", 1, [60, 9, 8])  # cut after 3 of 12 calls
    _journal(tmp_path, "random_log", 0, [50, 20] + [50] * 10)
    monkeypatch.setattr(tb, "plant_step_ms", lambda: 0.125)
    out = tmp_path / "page"
    common = ["--evaluator", "valley", "--work", str(tmp_path), "--out", str(out)]
    common += ["--calls", "12", "--seeds", "2", "--cases", "push_friction", "--disturbances", "1"]
    tb.main([*common, "--methods", "tuner,random_log", "--report-only"])
    data = json.loads((out / "tuner_benchmark_valley.json").read_text())
    methods = data["push_friction"]["methods"]
    assert methods["tuner"]["calls"] == [12] and methods["random_log"]["calls"] == [12]
    assert data["push_friction"]["best_reference"] == [10.0]
    assert data["missing_runs"] == [
        "push_friction tuner seed 1 (3 of 12 calls)",
        "push_friction random_log seed 1 (0 of 12 calls)",
    ]
    page = (out / "tuner_benchmark_valley.md").read_text()
    assert "**Partial.** 2 run(s) are not counted yet" in page
    assert "written from the journals (`--report-only`)" in page and "0.125 ms" in page
    assert "| tuner | 30 [30, 30] | 10 [10, 10] |" in page
    # Nothing walked: the journals are as they were.
    assert len(read_log(tmp_path / "push_friction/tuner/seed1" / LOG_NAME, ())) == 3
    with pytest.raises(SystemExit, match="no complete run"):
        tb.main([*common, "--methods", "optuna_tpe_log", "--report-only"])


def test_every_call_of_every_method_says_one_progress_line(tmp_path, capsys):
    args = _args(tmp_path, "--calls", "3")
    tb.run_peer("friction", "random_log", 0, args, _pool(), tb.valley)
    lines = [line for line in capsys.readouterr().out.splitlines() if line.strip()]
    assert [line.split(": ")[0] for line in lines] == ["friction random_log seed 0"] * 3
    assert [line.split("]")[0].split("[")[1] for line in lines] == [" 1/3", " 2/3", " 3/3"]
    assert lines[0].split("call ")[1].startswith("1  beta= 1000.00  gamma= 1000.00")
    tb._run_tuner("friction", "tuner", 0, args, _pool(), tb.valley)
    tuner = capsys.readouterr().out.splitlines()
    assert all(line.startswith("friction tuner seed 0: ") for line in tuner)
    counters = [line.split("[")[1].split("]")[0] for line in tuner if ": [" in line]
    assert counters == ["1/3", "2/3", "3/3"]


def test_a_case_counts_every_method_on_the_same_seeds_and_says_why_a_run_is_left_out(tmp_path):
    _journal(tmp_path, "tuner", 0, [30] * 11 + [10])
    _journal(tmp_path, "tuner", 1, [9] * 12)  # complete, but random_log has no seed 1
    _journal(tmp_path, "random_log", 0, [20] * 12)
    _journal(tmp_path, "random_log", 1, [20] * 5)
    journal = tmp_path / "push_friction" / "random_log" / "seed1" / LOG_NAME
    journal.write_bytes(journal.read_bytes() + b'{"call": 6, "co')  # a line being written
    before = journal.read_bytes()
    args = _args(tmp_path, "--calls", "12", "--seeds", "2", "--cases", "push_friction")
    args.disturbances = 1
    runs, missing = tb.sort_runs(args, ["tuner", "random_log", "optuna_gp_log"], ["optuna_gp_log"])
    assert {m: len(per_seed) for m, per_seed in runs["push_friction"].items()} == {
        "tuner": 1,
        "random_log": 1,
    }
    assert tb.summarise(runs["push_friction"], 12)["best_reference"] == [10.0]
    assert missing == [
        "push_friction tuner seed 1 (complete; held back until every method in the table has "
        "seed 1)",
        "push_friction random_log seed 1 (5 of 12 calls)",
        "push_friction optuna_gp_log: not installed",
    ]
    assert journal.read_bytes() == before  # read, not repaired: a sitting may be writing it
    args.disturbances = 4
    with pytest.raises(SystemExit, match="scored on other disturbances"):
        tb.sort_runs(args, ["tuner"])


def test_a_method_is_installed_when_its_sampler_packages_are(monkeypatch):
    assert tb.installed("tuner") and tb.installed("random_log") and tb.installed("grid")
    real = tb.importlib.util.find_spec
    monkeypatch.setattr(
        tb.importlib.util, "find_spec", lambda name: None if name == "torch" else real(name)
    )
    assert not tb.installed("optuna_gp_log")
    assert tb.installed("optuna_tpe_log") == (real("optuna") is not None)


def _walk(beta, gamma, cost, call):
    return {"call": call, "beta": beta, "gamma": gamma, "cost": cost, "fell": cost > 100}


def test_the_page_says_where_the_tuner_missed_and_what_its_surrogate_said_there(tmp_path):
    args = _args(tmp_path, "--calls", "8")
    levels = [(1000.0, 1000.0), (100.0, 100.0), (300.0, 30.0), (30.0, 300.0)]
    tuner = [_walk(b, g, 20.0 + b / 100 + g / 100, n) for n, (b, g) in enumerate(levels, 1)]
    peer = [_walk(1000.0, 1000.0, 30.0, 1), _walk(3.0, 3.0, 5.0, 2)]
    misses = tb.tuner_misses("push_friction", {"tuner": [tuner], "random_log": [peer]}, args)
    assert len(misses) == 1
    miss = misses[0]
    assert (miss["seed"], miss["by"], miss["point"], miss["cost"]) == (0, "random_log", [3, 3], 5)
    assert (miss["tuner_point"], miss["tuner_cost"]) == ([100.0, 100.0], 22.0)
    low, high = miss["surrogate_band"]
    assert low < miss["surrogate_cost"] < high
    assert miss["nearest_call_u"] == pytest.approx(math.sqrt(2) * math.log10(101 / 4))
    lines = "\n".join(tb._miss_lines(misses))
    assert "seed 0: random_log found J 5 at (3, 3); the tuner's best was 22, at (100, 100)" in lines
    # Within 5 % of the best any method found is no miss, nor a case without the tuner.
    close = [_walk(1000.0, 1000.0, 30.0, 1), _walk(3.0, 3.0, 21.5, 2)]
    assert tb.tuner_misses("push_friction", {"tuner": [tuner], "random_log": [close]}, args) == []
    assert tb.tuner_misses("push_friction", {"random_log": [peer]}, args) == []


def test_a_point_the_tuner_fell_around_is_ruled_out_and_a_far_one_left_open(tmp_path):
    args = _args(tmp_path, "--calls", "12")
    far = [(1000.0, 1000.0), (300.0, 1000.0), (1000.0, 300.0), (300.0, 300.0), (100.0, 1000.0),
           (1000.0, 100.0), (100.0, 300.0), (300.0, 100.0), (100.0, 100.0)]  # fmt: skip
    walks = [_walk(b, g, 20.0 + (b + g) / 200, n) for n, (b, g) in enumerate(far, 1)]
    # Falls all around (3, 3): the surrogate has seen the region, and it is bad.
    around = [(1.0, 3.0), (3.0, 1.0), (9.0, 3.0), (3.0, 9.0), (3.0, 3.5)]
    fell = [_walk(b, g, 700.0, 10 + n) for n, (b, g) in enumerate(around)]
    peer = [_walk(1000.0, 1000.0, 30.0, 1), _walk(3.0, 3.0, 5.0, 2)]
    ruled_out, left_open = (
        tb.tuner_misses("push_friction", {"tuner": [tuner], "random_log": [peer]}, args)[0]
        for tuner in (walks + fell, walks)
    )
    assert ruled_out["ruled_out"] and ruled_out["chance_below"] < 0.01
    assert ruled_out["nearest_call_u"] == pytest.approx(math.log10(4.5 / 4))
    assert not left_open["ruled_out"] and left_open["chance_below"] > tb.ONE_SIGMA_TAIL
    assert left_open["nearest_call_scales"] > ruled_out["nearest_call_scales"]
    assert ruled_out["lcb_cost"] > ruled_out["tuner_cost"] > left_open["lcb_cost"]
    # The LCB is lowest on the lattice far from the calls, where the surrogate knows
    # least: below w = 100 in both weights (the calls are all at 100 or more), and
    # away from the falls around (3, 3) when it has them.
    for miss in (ruled_out, left_open):
        assert miss["lcb_lowest_cost"] <= miss["lcb_cost"]
        assert min(miss["lcb_lowest_point"]) < 100.0
    assert ruled_out["lcb_lowest_cost"] > left_open["lcb_lowest_cost"]
    assert "it had ruled the point out" in tb._miss_lines([ruled_out])[-2]
    assert "Its LCB (mean less 1.96 sigma) rates the point J" in tb._miss_lines([ruled_out])[-2]
    assert "not below the tuner's best, and is lowest at (" in tb._miss_lines([ruled_out])[-2]
    assert "the tuner's calls never came near it" in tb._miss_lines([left_open])[-2]


def test_the_misses_of_a_seed_only_some_methods_ran_compare_those_methods(tmp_path):
    args = _args(tmp_path, "--calls", "8")
    tuner = [[_walk(1000.0, 1000.0, 30.0, 1), _walk(100.0, 100.0, 20.0, 2)]] * 2
    peer = [[_walk(1000.0, 1000.0, 30.0, 1), _walk(3.0, 3.0, 5.0, 2)]]
    misses = tb.tuner_misses("push_friction", {"tuner": tuner, "random_log": peer}, args)
    assert [m["seed"] for m in misses] == [0]


def test_the_verdicts_compare_the_tuner_with_every_peer_and_the_grid_at_its_25():
    def run(*costs):
        return [{"cost": c, "fell": False} for c in costs]

    tuner = run(*[30.0] * 14, 12.0, *[30.0] * 15)  # best 12 after 15 calls
    peer = run(*[30.0] * 14, 15.0, *[30.0] * 14, 10.0)  # 15 after 15, 10 after 30
    grid = run(*[40.0] * 24, 11.0)
    summary = tb.summarise({"tuner": [tuner], "random_log": [peer], "grid": [grid]}, 30)
    after_15, after_30 = tb._verdicts(summary["methods"], 30)
    assert after_15 == (
        "After 15 calls the tuner's median best J, 12, is below random_log (15), NOT below "
        "grid (11; 9 % above)."
    )
    assert after_30 == (
        "After 30 calls the tuner's median best J, 12, is NOT below random_log (10; 20 % above), "
        "NOT below grid (11; 9 % above)."
    )
    alone = tb.summarise({"tuner": [tuner]}, 30)
    assert tb._verdicts(alone["methods"], 30) == []


def _variant_runs(args, methods: tuple[str, ...]) -> tuple[dict, dict]:
    """The runs of ``methods`` on push_friction seed 0 of the stand-in, and their
    (beta, gamma) per call."""
    runs = {
        method: tb._run_tuner("push_friction", method, 0, args, _pool(), tb.valley)
        for method in methods
    }
    points = {m: [(r["beta"], r["gamma"]) for r in records] for m, records in runs.items()}
    return runs, points


def test_the_lcb_variant_runs_the_tuner_with_lcb_and_departs_from_it_after_the_initial_points(
    tmp_path,
):
    args = _args(tmp_path, "--calls", "10", "--disturbances", "2")
    _, points = _variant_runs(args, ("tuner", "tuner_lcb"))
    for method, acq_func in (("tuner", "gp_hedge"), ("tuner_lcb", "LCB")):
        run = json.loads((tb._folder(args, "push_friction", method, 0) / "run.json").read_text())
        assert f'"acq_func": "{acq_func}"' in json.dumps(run)
    # The same first point and initial design (the seed's), then the acquisitions' own points.
    assert points["tuner"][:6] == points["tuner_lcb"][:6]
    assert points["tuner"][6:] != points["tuner_lcb"][6:]


def test_the_lcb_sobol_variant_draws_its_initial_points_from_a_sobol_design(tmp_path):
    args = _args(tmp_path, "--calls", "6", "--disturbances", "2")
    _, points = _variant_runs(args, ("tuner_lcb", "tuner_lcb_sobol"))
    folder = tb._folder(args, "push_friction", "tuner_lcb_sobol", 0)
    fingerprint = json.loads((folder / "run.json").read_text())["fingerprint"]
    assert (fingerprint["acq_func"], fingerprint["initial_design"]) == ("LCB", "sobol")
    assert points["tuner_lcb_sobol"][0] == points["tuner_lcb"][0] == (1000.0, 1000.0)
    pairs = zip(points["tuner_lcb_sobol"][1:], points["tuner_lcb"][1:], strict=True)
    assert all(a != b for a, b in pairs)


def test_the_cap_falls_variant_tells_the_surrogate_capped_costs_and_moves_its_later_points(
    tmp_path,
):
    args = _args(tmp_path, "--calls", "10", "--disturbances", "2")
    runs, points = _variant_runs(args, ("tuner", "tuner_cap_falls"))
    folder = tb._folder(args, "push_friction", "tuner_cap_falls", 0)
    fingerprint = json.loads((folder / "run.json").read_text())["fingerprint"]
    assert (fingerprint["cost_transform"], fingerprint["cost_cap"]) == ("log_capped", 100.0)
    # The records keep J itself: the cap is only what the surrogate is told.
    assert max(r["cost"] for r in runs["tuner_cap_falls"]) > 100.0
    assert points["tuner"][:6] == points["tuner_cap_falls"][:6]
    assert points["tuner"][6:] != points["tuner_cap_falls"][6:]


def test_a_walk_page_links_to_the_section_that_reads_its_figures():
    docs = tb.ROOT / "docs"
    assert "](tuning.md#on-the-robust-objective-the-goal-is-not-met)" in tb._reading_line(docs)
    lcb = tb._reading_line(docs / "tuner_benchmark" / "lcb")
    assert "](../../tuning.md#on-the-robust-objective-the-goal-is-not-met)" in lcb
    # The anchor is GitHub's for the section's heading, which must exist.
    headings = tb.READING.read_text().splitlines()
    assert "### On the robust objective: the goal is not met" in headings
