"""The target size controller (paper eq. 1 and 2) and the story's phases (SPEC sections 4, 6).

Plain Python: it knows nothing of MuJoCo or torch. One controller runs one story: ask
`next_size()` before each episode, tell `record(success)` after it, stop when `done`.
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
        self.successes_at_min = 0
        self.fine_tune_left: int | None = None  # None until the fine-tune phase starts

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

    def record(self, success: bool) -> None:
        """The outcome of the episode that ran at the last `next_size()`."""
        self.outcomes.append(int(success))
        self.episode += 1
        if self.fine_tune_left is not None:
            self.fine_tune_left -= 1
        elif success and self.at_min():
            self.successes_at_min += 1
            if self.successes_at_min >= self.story.reliable_successes:
                self.fine_tune_left = self.story.fine_tune_episodes

    @property
    def solved(self) -> bool:
        """The learner reached the true target reliably (the fine-tune phase began)."""
        return self.fine_tune_left is not None

    @property
    def done(self) -> bool:
        return ((self.solved and self.fine_tune_left <= 0)
                or self.episode >= self.story.max_episodes)

    # --- persistence ----------------------------------------------------------------------
    _STATE = ("episode", "size", "successes_at_min", "fine_tune_left")

    def state_dict(self) -> dict:
        return {**{k: getattr(self, k) for k in self._STATE}, "outcomes": list(self.outcomes)}

    def load_state_dict(self, d: dict) -> None:
        for k in self._STATE:
            setattr(self, k, d[k])
        self.outcomes = deque(d["outcomes"], maxlen=self.c.window)
