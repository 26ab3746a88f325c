"""Errors the command line turns into messages and exit codes (no heavy imports here)."""


class RunExistsError(FileExistsError):
    """The run directory exists and is not empty, and no resume was asked for."""


class NonFiniteLossError(RuntimeError):
    """A loss became NaN or infinite: the run stops; the last good checkpoint stays."""


class RenderError(RuntimeError):
    """No OpenGL context could be made: the message says which backend and what to install."""


class NativeBuildError(RuntimeError):
    """agent.update: native could not build its C update (no C compiler, or it failed)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (a scheduler's stop, `kill PID`): handled as a Ctrl-C, with exit code 143."""
