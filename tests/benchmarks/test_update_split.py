"""benchmarks/update_split.py: exclusive times of an update's parts, on a fake clock."""

import math
import sys

import pytest

from tests.benchmarks.scripts import load_script

split = load_script("update_split")


class FakeClock:
    """A clock that moves only when a fake function says it spent time."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now

    def spend(self, seconds: float) -> None:
        self.now += seconds


def _call_tree(clock: FakeClock, timer):
    """One update whose parts call each other; returns the update (a root call)."""
    step = timer.part("model_steps", lambda s: clock.spend(s))

    def cost_value():  # 3 s of its own, calling a 4 s model step
        clock.spend(1.0)
        step(4.0)
        clock.spend(2.0)

    def jacobian(depth):  # itself inside itself: 1 s, then 2 s inside
        clock.spend(1.0 if depth == 0 else 2.0)
        if depth == 0:
            jacobian_part(1)

    jacobian_part = timer.part("jacobians", jacobian)
    cost = timer.part("cost_values", cost_value)
    backward = timer.part("backward_pass", lambda: clock.spend(5.0))

    def update():
        clock.spend(1.0)  # rest
        step(2.0)
        cost()
        backward()
        jacobian_part(0)
        clock.spend(0.5)  # rest
        return "solved"

    return timer.root(update)


def test_a_nested_call_counts_for_the_inner_part_only():
    clock = FakeClock()
    timer = split.SplitTimer(clock)
    update = _call_tree(clock, timer)
    assert update() == "solved"
    (record,) = timer.updates
    assert record["model_steps"] == 6.0  # 2 s directly, 4 s inside the cost value
    assert record["cost_values"] == 3.0  # 7 s inside it, minus the inner step's 4 s
    assert record["jacobians"] == 3.0  # the nested call's 2 s counted once
    assert record["backward_pass"] == 5.0
    assert record["quadratisation"] == 0.0
    assert record["total"] == 18.5
    assert record["rest"] == 1.5
    assert record["calls"] == 6  # two steps, a cost value, a backward pass, two Jacobians
    assert timer.part_calls == {
        "model_steps": 2, "backward_pass": 1, "jacobians": 2, "cost_values": 1,
        "quadratisation": 0,
    }  # fmt: skip


def test_the_summary_shares_add_up_to_one_and_the_medians_are_per_update():
    clock = FakeClock()
    timer = split.SplitTimer(clock)
    update = _call_tree(clock, timer)
    for _ in range(3):
        update()
    backward_only = timer.root(timer.part("backward_pass", lambda: clock.spend(1.5)))
    backward_only()
    summary = split.summary(timer.updates)
    assert summary["updates"] == 4
    total = 3 * 18.5 + 1.5
    assert summary["shares"]["backward_pass"] == pytest.approx((3 * 5.0 + 1.5) / total)
    assert summary["shares"]["model_steps"] == pytest.approx(3 * 6.0 / total)
    assert math.fsum(summary["shares"].values()) == pytest.approx(1.0)
    assert summary["ms_median"]["model_steps"] == 6000.0  # median of 6, 6, 6, 0 s
    assert summary["ms_median"]["total"] == 18500.0
    assert summary["wrapped_calls_per_update"] == pytest.approx((3 * 6 + 1) / 4)


def test_parts_outside_an_update_and_nested_updates_are_plain_calls():
    clock = FakeClock()
    timer = split.SplitTimer(clock)
    step = timer.part("model_steps", lambda: clock.spend(1.0))
    step()  # outside any update: not timed
    assert timer.updates == [] and timer.part_calls["model_steps"] == 0
    inner = timer.root(step)
    outer = timer.root(lambda: (inner(), clock.spend(2.0)))
    outer()
    (record,) = timer.updates  # the inner root is a plain call inside the outer one
    assert record["model_steps"] == 1.0 and record["rest"] == 2.0 and record["total"] == 3.0


def test_a_part_that_raises_is_timed_and_leaves_the_timer_usable():
    clock = FakeClock()
    timer = split.SplitTimer(clock)

    def failing_step():
        clock.spend(2.0)
        raise FloatingPointError("diverged")

    step = timer.part("model_steps", failing_step)

    def update():
        try:
            step()
        except FloatingPointError:
            clock.spend(1.0)

    timer.root(update)()
    timer.root(update)()
    assert [u["model_steps"] for u in timer.updates] == [2.0, 2.0]
    assert [u["rest"] for u in timer.updates] == [1.0, 1.0]


def test_an_unknown_part_and_an_empty_run_are_errors():
    timer = split.SplitTimer(FakeClock())
    with pytest.raises(ValueError, match="unknown part 'kinematics'"):
        timer.part("kinematics", print)
    with pytest.raises(split.SplitError, match="no update was timed"):
        split.summary([])


def test_check_seen_names_a_part_the_updates_never_called():
    clock = FakeClock()
    timer = split.SplitTimer(clock)
    step = timer.part("model_steps", lambda: clock.spend(1.0))
    timer.root(step)()
    with pytest.raises(split.SplitError, match="called no backward_pass, cost_values, quadrat"):
        split.check_seen(timer, jacobians_computed=0)
    with pytest.raises(split.SplitError, match="jacobians"):
        split.check_seen(timer, jacobians_computed=3)


class FakeModel:
    """An internal model's class: what install() wraps on it."""

    def step(self, x, u):
        return x

    def step_derivatives(self, x, u):
        return x, None, None


def test_install_wraps_the_controllers_functions_and_puts_them_back():
    import rwalk_drake.control.ilqg_controller as controller_module
    from rwalk_drake.control.whole_body_problem import WholeBodyProblem

    definition = sys.modules["rwalk_drake.ilqg.backward_pass"]

    callers = [m for m in split.backward_pass_owners() if m is not definition]
    assert sys.modules["rwalk_drake.ilqg.solver"] in callers
    originals = (
        controller_module.solve,
        WholeBodyProblem.step,
        WholeBodyProblem.quadratize,
        FakeModel.step,
        definition.backward_pass,
    )
    timer = split.SplitTimer(FakeClock())
    with split.install(timer, FakeModel):
        assert controller_module.solve is not originals[0]
        assert controller_module.solve.__wrapped__ is originals[0]
        assert WholeBodyProblem.quadratize.__wrapped__ is originals[2]
        assert FakeModel.step.__wrapped__ is originals[3]
        assert all(m.backward_pass.__wrapped__ is originals[4] for m in callers)
        # Outside an update a wrapped call is a plain call.
        assert FakeModel().step(1.0, 2.0) == 1.0
    assert (
        controller_module.solve,
        WholeBodyProblem.step,
        WholeBodyProblem.quadratize,
        FakeModel.step,
        definition.backward_pass,
    ) == originals
    assert all(m.backward_pass is originals[4] for m in callers)


def test_install_names_a_function_it_cannot_find():
    class NoDerivatives:
        def step(self, x, u):
            return x

    import rwalk_drake.control.ilqg_controller as controller_module
    from rwalk_drake.control.whole_body_problem import WholeBodyProblem

    with pytest.raises(split.SplitError, match=r"NoDerivatives has no step_derivatives\(\)"):
        with split.install(split.SplitTimer(FakeClock()), NoDerivatives):
            pass
    assert "step_derivatives" not in vars(NoDerivatives)
    # Nothing is left wrapped.
    assert not hasattr(WholeBodyProblem.step, "__wrapped__")
    assert not hasattr(controller_module.solve, "__wrapped__")
