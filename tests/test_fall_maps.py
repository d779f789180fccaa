"""examples/fall_maps.py with a fake walk: resume, common draws, stronger cases, page, bad input."""

import json

import pytest

from rwalk_drake.tuning.seeds import held_out_seeds
from rwalk_drake.tuning.statistics import wilson_ci95
from tests.support.examples import load_example

#: Every request the fake walk received, in order.
CALLS: list[dict] = []


def fake_walk(request):
    """Falls at beta = gamma = 0 on the push cases (every draw); J grows with the weights."""
    case = request.experiment.scenarios[request.scenario]
    beta, gamma = request.weights["beta"], request.weights["gamma"]
    CALLS.append(
        {
            "scenario": request.scenario,
            "beta": beta,
            "gamma": gamma,
            "seed": request.seed,
            "randomised": request.randomised,
            "magnitude_range": list(case.pushes.magnitude_range),
            "friction_range": list(case.friction_range),
            "duration": request.duration,
            "backend": request.experiment.walk.controller.model.backend,
        }
    )
    fell = case.push and beta == 0.0 and gamma == 0.0
    cost = 5.0 + beta / 100.0 + gamma / 100.0 + (request.seed % 7) + (500.0 if fell else 0.0)
    return {"cost": cost, "fell": fell, "fall_reason": "pushed over" if fell else ""}


def _module():
    return load_example("fall_maps")


ARGS = ["--cases", "push,friction", "--strengths", "1,stronger", "--grid", "0,1000"]
ARGS += ["--draws", "3", "--duration", "1", "--workers", "1"]


def _run(module, out, *extra):
    CALLS.clear()
    assert module.main([*ARGS, "--out", str(out), *extra], evaluator=fake_walk) == 0
    return list(CALLS)


def test_a_rerun_evaluates_only_the_missing_and_the_cut_cells(tmp_path):
    module = _module()
    out = tmp_path / "maps"
    assert len(_run(module, out)) == 2 * 2 * 4 * 3
    log = out / "fall_maps.jsonl"
    lines = log.read_text().splitlines()
    assert len(lines) == 48
    kept, dropped, cut = lines[:-6], lines[-5:], lines[-6]
    log.write_text("\n".join(kept) + "\n" + cut[: len(cut) // 2])  # interrupted mid-line
    again = _run(module, out)
    wanted = [json.loads(line) for line in [cut, *dropped]]
    assert sorted((c["beta"], c["gamma"], c["seed"]) for c in again) == sorted(
        (r["beta"], r["gamma"], r["seed"]) for r in wanted
    )
    assert _run(module, out) == []  # all there
    records = [json.loads(line) for line in log.read_text().splitlines() if line.endswith("}")]
    keys = {(r["case"], r["strength"], r["beta"], r["gamma"], r["draw"]) for r in records}
    assert len(keys) == 48
    # Another duration is another walk: nothing of the log is reused.
    assert len(_run(module, out, "--cases", "push", "--strengths", "1", "--duration", "2")) == 12


def test_each_walk_is_logged_before_the_next_one_starts(tmp_path):
    """In this process (one worker) too: an interruption loses at most the walk under way."""
    module = _module()
    log = tmp_path / "fall_maps.jsonl"
    logged_before = []

    def logged_walk(request):
        logged_before.append(len(log.read_text().splitlines()) if log.is_file() else 0)
        return fake_walk(request)

    argv = [*ARGS, "--cases", "push", "--strengths", "1", "--out", str(tmp_path)]
    assert module.main(argv, evaluator=logged_walk) == 0
    assert logged_before == list(range(12))


def test_the_walk_config_comes_from_config_and_set_layers_and_a_changed_one_walks_again(
    tmp_path,
):
    module = _module()
    slice_ = ["--cases", "friction", "--strengths", "1"]
    assert {c["backend"] for c in _run(module, tmp_path, *slice_)} == {"drake"}
    mujoco = ["--set", "walk: {controller: {model: {backend: mujoco}}}"]
    calls = _run(module, tmp_path, *slice_, *mujoco)
    assert len(calls) == 12 and {c["backend"] for c in calls} == {"mujoco"}
    assert _run(module, tmp_path, *slice_, *mujoco) == []


def test_every_setting_meets_the_same_held_out_draws(tmp_path):
    module = _module()
    calls = _run(module, tmp_path)
    seeds = held_out_seeds(module.DEFAULT_SEED, 3)
    assert all(c["randomised"] and c["duration"] == 1.0 for c in calls)
    by_setting: dict[tuple, set] = {}
    for c in calls:
        by_setting.setdefault((c["scenario"], c["beta"], c["gamma"]), set()).add(c["seed"])
    assert len(by_setting) == 2 * 2 * 4
    assert all(s == set(seeds) for s in by_setting.values())
    records = [json.loads(line) for line in (tmp_path / "fall_maps.jsonl").read_text().splitlines()]
    assert all(r["seed"] == seeds[r["draw"]] for r in records)


def test_the_stronger_strength_walks_the_stronger_case(tmp_path):
    calls = _run(_module(), tmp_path)
    push = {tuple(c["magnitude_range"]) for c in calls if c["scenario"] == "push"}
    strong = {tuple(c["magnitude_range"]) for c in calls if c["scenario"] == "push_stronger"}
    assert push == {(84.0, 140.0)}
    (strong_range,) = strong
    assert strong_range == pytest.approx((117.6, 196.0))
    friction = {tuple(c["friction_range"]) for c in calls if c["scenario"] == "friction_stronger"}
    (friction_range,) = friction
    assert friction_range == pytest.approx((0.056, 0.105))


def test_the_between_strength_walks_the_case_between_it_and_the_stronger(tmp_path):
    module = _module()
    calls = _run(module, tmp_path, "--cases", "push", "--strengths", "between")
    (between_range,) = {tuple(c["magnitude_range"]) for c in calls}
    assert {c["scenario"] for c in calls} == {"push_between"}
    assert between_range == pytest.approx((100.8, 168.0))
    summary = json.loads((tmp_path / "fall_maps.json").read_text())
    assert summary["strength_factors"]["between"]["push"] == pytest.approx(1.2)
    page = (tmp_path / "fall_maps.md").read_text()
    assert "Strength `between`: pushes x1.2, friction x0.85, model errors x1.25." in page
    assert "## push, strength between (3 held-out draws per cell)" in page


def test_the_summary_the_page_and_the_figures(tmp_path):
    module = _module()
    result = tmp_path / "tuning" / "friction" / "result.json"
    result.parent.mkdir(parents=True)
    result.write_text(json.dumps({"recommended_weights": {"alpha": 1, "beta": 10, "gamma": 400}}))
    pattern = str(tmp_path / "tuning" / "<case>" / "result.json")
    _run(module, tmp_path, "--tuned", "push=3,0.5", "--tuned-from", pattern)
    summary = json.loads((tmp_path / "fall_maps.json").read_text())
    assert summary["tuned"] == {"push": {"beta": 3.0, "gamma": 0.5},
                                "friction": {"beta": 10.0, "gamma": 400.0}}  # fmt: skip
    cells = summary["maps"]["push"]["1"]["cells"]
    corner = next(c for c in cells if c["beta"] == 0.0 and c["gamma"] == 0.0)
    assert (corner["falls"], corner["draws"], corner["fall_rate"]) == (3, 3, 1.0)
    assert corner["fall_rate_ci95"] == pytest.approx(list(wilson_ci95(3, 3)))
    seeds = held_out_seeds(module.DEFAULT_SEED, 3)
    assert corner["cost_mean"] == pytest.approx(505.0 + sum(s % 7 for s in seeds) / 3)
    assert summary["maps"]["push"]["1"]["calibration"]["calibrated"] is True
    experiment = module.load_experiment(None)
    for case, strength in (("push", "1"), ("friction", "stronger")):
        walks = module.map_experiment(experiment, case, strength)
        sha = module.experiment_fingerprint(walks)
        assert summary["maps"][case][strength]["experiment_sha256"] == sha
    assert summary["maps"]["friction"]["stronger"]["calibration"]["calibrated"] is False
    page = (tmp_path / "fall_maps.md").read_text().splitlines()
    (push_line,) = [line for line in page if line.startswith("- **push**")]
    assert "strength 1: **yes** (lowest 0 % at (1000, 0), highest 100 % at (0, 0))" in push_line
    (friction_line,) = [line for line in page if line.startswith("- **friction**")]
    assert friction_line.count("**no**") == 2
    assert "| 0 | 3/3, J " in "\n".join(page)  # the gamma = 0 row of push's table
    for name in ("push_1", "push_stronger", "friction_1", "friction_stronger"):
        assert (tmp_path / f"fall_map_{name}.png").stat().st_size > 1000
        assert f"](fall_map_{name}.png)" in "\n".join(page)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--cases", "push,walk"], "unknown or undisturbed case 'walk'"),
        (["--cases", "none"], "unknown or undisturbed case 'none'"),
        (["--grid", "0,1001"], "--grid values must be distinct and in [0, 1000]"),
        (["--grid=-1,10"], "--grid values must be distinct and in [0, 1000]"),
        (["--draws", "0"], "--draws must be >= 1"),
        (["--draws", "x"], "invalid int value"),
        (["--strengths", "2"], "unknown strength '2'"),
        (["--tuned", "push=1"], "--tuned must be CASE=BETA,GAMMA"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, extra, message):
    module = _module()
    CALLS.clear()
    try:
        code = module.main([*ARGS, "--out", str(tmp_path), *extra], evaluator=fake_walk)
    except SystemExit as exit_info:
        code = exit_info.code
    assert code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err
    assert not CALLS and not (tmp_path / "fall_maps.jsonl").exists()


def test_report_only_walks_nothing_and_each_map_counts_its_complete_draws(tmp_path):
    module = _module()
    _run(module, tmp_path)  # 3 draws in every cell
    assert _run(module, tmp_path, "--report-only", "--draws", "5") == []
    summary = json.loads((tmp_path / "fall_maps.json").read_text())
    assert summary["maps"]["push"]["1"]["draws"] == 3
    # Extend push at strength 1 to 5 draws, then cut one cell's fifth draw.
    _run(module, tmp_path, "--cases", "push", "--strengths", "1", "--draws", "5")
    log = tmp_path / "fall_maps.jsonl"
    lines = log.read_text().splitlines()
    cut = next(i for i, line in enumerate(lines) if '"draw": 4' in line)
    log.write_text("\n".join(lines[:cut] + lines[cut + 1 :]) + "\n")
    assert _run(module, tmp_path, "--report-only", "--draws", "5") == []
    summary = json.loads((tmp_path / "fall_maps.json").read_text())
    assert summary["maps"]["push"]["1"]["draws"] == 4
    assert summary["maps"]["push"]["stronger"]["draws"] == 3
    corner = next(c for c in summary["maps"]["push"]["1"]["cells"] if c["beta"] == c["gamma"] == 0)
    assert (corner["falls"], corner["draws"]) == (4, 4)
    page = (tmp_path / "fall_maps.md").read_text()
    assert "## push, strength 1 (4 held-out draws per cell)" in page
    assert "## friction, strength stronger (3 held-out draws per cell)" in page


def test_report_only_without_a_complete_map_fails_with_one_line(tmp_path, capsys):
    module = _module()
    CALLS.clear()
    assert module.main([*ARGS, "--out", str(tmp_path), "--report-only"], evaluator=fake_walk) == 1
    assert CALLS == [] or not any(CALLS)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no map of the cases asked has a draw in every cell" in err[0]
