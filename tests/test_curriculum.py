import pytest

from arm_reach.config import CurriculumConfig, StoryConfig
from arm_reach.curriculum import ADAPT, FINE_TUNE, INIT, TargetSizeController

C = CurriculumConfig(episode_threshold=3, window=4, performance_threshold=0.75, s_min=0.01,
                     s_max=0.02, delta_plus=0.004, delta_minus=0.002)
S = StoryConfig(reliable_successes=2, fine_tune_episodes=3, max_episodes=100)
BASE = CurriculumConfig(**{**C.__dict__, "condition": "baseline"})  # always at S_min


def run(outcomes, curriculum=C, story=S):
    """Feed a success sequence; return [(phase, size)] of the episodes that ran."""
    ctl = TargetSizeController(curriculum, story)
    trace = []
    for ok in outcomes:
        if ctl.done:
            break
        phase = ctl.phase
        trace.append((phase, round(ctl.next_size(), 9)))
        ctl.record(ok)
    return trace, ctl


def test_init_then_grow_with_clamp_at_s_max():
    trace, ctl = run([0] * 7)
    assert trace == [(INIT, 0.01)] * 3 + [(ADAPT, 0.014), (ADAPT, 0.018), (ADAPT, 0.02),
                                          (ADAPT, 0.02)]
    assert not ctl.done and not ctl.solved


def test_shrink_slowly_with_clamp_at_s_min_then_fine_tune():
    # fail the init episodes, grow twice, then succeed: MAS rises past 0.75, the target shrinks
    outcomes = [0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1]
    trace, ctl = run(outcomes)
    sizes = [s for _, s in trace]
    assert sizes[:5] == [0.01, 0.01, 0.01, 0.014, 0.018]
    # after the 5 failures MAS = 1/4, 2/4, 3/4 ... : grows until MAS >= 0.75
    assert sizes[5:8] == [0.02, 0.02, 0.02]
    assert sizes[8:12] == [0.018, 0.016, 0.014, 0.012]
    assert sizes[12] == 0.01  # clamped at S_min (floating steps land exactly on it)
    # successes at S_min: episode 12 and 13 -> reliable (2) -> fine-tune follows
    assert ctl.solved and ctl.phase == FINE_TUNE


def test_fine_tune_runs_exact_count_at_s_min_whatever_the_outcome():
    trace, ctl = run([1, 1, 0, 0, 0, 0, 0, 0])
    assert [p for p, _ in trace] == [INIT, INIT, FINE_TUNE, FINE_TUNE, FINE_TUNE]
    assert all(s == 0.01 for _, s in trace)
    assert ctl.done and ctl.solved and ctl.episode == 5


def test_successes_above_s_min_do_not_count():
    trace, ctl = run([0, 0, 0, 1, 1, 1, 1])  # successes at 0.014 .. 0.02
    assert all(s > 0.01 for _, s in trace[3:])
    assert ctl.successes_at_min == 0 and not ctl.solved


def test_max_episodes_ends_unsolved():
    trace, ctl = run([0] * 50, story=StoryConfig(reliable_successes=2, fine_tune_episodes=3,
                                                 max_episodes=10))
    assert len(trace) == 10 and ctl.done and not ctl.solved


def test_baseline_never_grows():
    trace, _ = run([0] * 20, curriculum=CurriculumConfig(**{**C.__dict__,
                                                            "condition": "baseline"}))
    assert {s for _, s in trace} == {0.01}
    assert trace[5][0] == ADAPT  # same phases, same code path


def test_mas_is_eq1():
    _, ctl = run([1, 0, 1, 1, 1, 0])
    assert ctl.mas() == pytest.approx(3 / 4)  # the last 4 (the window): 1, 1, 1, 0


def test_mas_over_a_window_not_yet_full_counts_the_missing_episodes_as_failures():
    """Eq. 1 sums over the window and divides by its length W, so two successes in a row do not
    make MAS 1 before W episodes have run (with E_thr >= W, as in the paper's 20 and 20, the
    window is full before the size first adapts)."""
    _, ctl = run([1, 1])
    assert ctl.mas() == pytest.approx(2 / 4)


def test_consecutive_rule_resets_the_count_on_a_failure():
    story = StoryConfig(reliable_successes=3, fine_tune_episodes=2, max_episodes=100)
    _, ctl = run([1, 1, 0, 1, 1], curriculum=BASE, story=story)  # all at S_min
    assert ctl.successes_at_min == 2 and not ctl.solved
    ctl.record(True)
    assert ctl.solved


def test_cumulative_rule_counts_over_the_story():
    story = StoryConfig(end_rule="cumulative", reliable_successes=3, fine_tune_episodes=2,
                        max_episodes=100)
    _, ctl = run([1, 1, 0, 1], curriculum=BASE, story=story)
    assert ctl.solved and ctl.successes_at_min == 3


def test_episodes_above_s_min_reset_the_consecutive_count():
    story = StoryConfig(reliable_successes=2, fine_tune_episodes=2, max_episodes=100)
    ctl = TargetSizeController(C, story)
    ctl.next_size()
    ctl.record(True)  # one success at S_min
    ctl.size = 0.014  # the next episode ran above S_min
    ctl.record(True)
    assert ctl.successes_at_min == 0 and not ctl.solved


def test_step_cap_ends_an_unsolved_story_but_not_a_fine_tune():
    story = StoryConfig(reliable_successes=2, fine_tune_episodes=3, max_episodes=100,
                        max_steps=250)
    ctl = TargetSizeController(C, story)
    for _ in range(2):
        ctl.next_size()
        ctl.record(False, 100)
    assert not ctl.done
    ctl.next_size()
    ctl.record(False, 100)  # 300 steps: over the cap, checked after the episode
    assert ctl.done and not ctl.solved and ctl.steps == 300
    solved = TargetSizeController(C, story)
    for ok in (1, 1, 0):  # solved after two episodes, then fine-tune past the cap
        solved.next_size()
        solved.record(bool(ok), 200)
    assert solved.solved and not solved.done


def test_reliability_is_the_fine_tune_success_rate():
    _, ctl = run([1, 1, 1, 0, 1])  # solved after 2, then fine-tune: 1, 0, 1
    assert ctl.done and ctl.reliability == pytest.approx(2 / 3)
    _, unsolved = run([0] * 5)
    assert unsolved.reliability != unsolved.reliability  # NaN: no fine-tune phase
