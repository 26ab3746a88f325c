"""The target size controller (paper eq. 1 and 2) and the story's phases (SPEC sections 4, 6).

Plain Python: it knows nothing of MuJoCo or torch. One controller runs one story: ask
`next_size()` before each episode, tell `record(success, steps)` after it, stop when `done`.
The story's end (SPEC section 6): `reliable_successes` successes at S_min in a row
(`end_rule: consecutive`, the paper's) or in all (`cumulative`) start the fine-tune phase; a
story not solved within `max_steps` learning steps or `max_episodes` episodes ends unsolved.
The baseline condition is the same controller with S_max = S_min, so the target never grows.
"""

from __future__ import annotations

from collections import deque

from arm_reach.config import CurriculumConfig, StoryConfig

INIT, ADAPT, FINE_TUNE = "init", "adapt", "fine_tune"
_EPS = 1e-9  # sizes this close to S_min are S_min (repeated float steps must land on it)


class TargetSizeController:
    """Target size T_S over the episodes of one story."""

    def __init__(self, curriculum: CurriculumConfig, story: StoryConfig):
        self.c, self.story = curriculum, story
        self.s_max = curriculum.s_min if curriculum.condition == "baseline" else curriculum.s_max
        self.episode = 0  # E_N: episodes finished in this story
        self.size = curriculum.s_min  # T_S of the current episode
        self.outcomes: deque[int] = deque(maxlen=curriculum.window)  # 1 success, 0 failure
        self.steps = 0  # learning steps of this story
        self.successes_at_min = 0  # in a row (consecutive) or in all (cumulative)
        self.fine_tune_left: int | None = None  # None until the fine-tune phase starts
        self.fine_tune_successes = 0

    # --- eq. 1: moving average of success ---------------------------------------------------
    def mas(self) -> float:
        return sum(self.outcomes) / self.c.window

    # --- eq. 2: the size of the next episode ------------------------------------------------
    @property
    def phase(self) -> str:
        if self.fine_tune_left is not None:
            return FINE_TUNE
        return INIT if self.episode < self.c.episode_threshold else ADAPT

    def next_size(self) -> float:
        """T_S for the coming episode (call once per episode, before it)."""
        c = self.c
        if self.phase in (INIT, FINE_TUNE):
            size = c.s_min
        elif self.mas() < c.performance_threshold:
            size = min(self.size + c.delta_plus, self.s_max)  # grow quickly
        else:
            size = max(self.size - c.delta_minus, c.s_min)  # shrink slowly
        self.size = c.s_min if size <= c.s_min + _EPS else size
        return self.size

    def at_min(self) -> bool:
        return self.size <= self.c.s_min + _EPS

    def record(self, success: bool, steps: int = 0) -> None:
        """The outcome and length of the episode that ran at the last `next_size()`."""
        self.outcomes.append(int(success))
        self.episode += 1
        self.steps += steps
        if self.fine_tune_left is not None:
            self.fine_tune_left -= 1
            self.fine_tune_successes += int(success)
        elif success and self.at_min():
            self.successes_at_min += 1
            if self.successes_at_min >= self.story.reliable_successes:
                self.fine_tune_left = self.story.fine_tune_episodes
        elif self.story.end_rule == "consecutive":
            self.successes_at_min = 0  # a failure, or an episode above S_min

    @property
    def solved(self) -> bool:
        """The learner reached the true target reliably (the fine-tune phase began)."""
        return self.fine_tune_left is not None

    @property
    def reliability(self) -> float:
        """Success rate of the fine-tune episodes run so far (NaN before the phase starts)."""
        ran = self.story.fine_tune_episodes - self.fine_tune_left if self.solved else 0
        return self.fine_tune_successes / ran if ran else float("nan")

    @property
    def done(self) -> bool:
        if self.solved:
            return self.fine_tune_left <= 0
        cap = self.story.max_steps
        return self.episode >= self.story.max_episodes or (cap is not None and self.steps >= cap)
