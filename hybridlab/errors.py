"""The two kinds of failure hybridlab reports (as mosaik does): setup errors and run errors.

Library code raises these; only the command-line entry point turns them into a one-line message and an
exit code.
"""

from __future__ import annotations

import sys
from collections.abc import Callable


class HybridlabError(Exception):
    """Base class of every error hybridlab raises on purpose."""


class ConfigError(HybridlabError, ValueError):
    """The configuration is invalid. Carries every problem found, not just the first."""

    def __init__(self, problems: list[str] | str) -> None:
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        super().__init__("; ".join(self.problems))


class RunError(HybridlabError, RuntimeError):
    """A valid configuration failed while running (solver failure, non-finite state, ...)."""


class CodecError(RunError):
    """Bytes received on the wire that are not a valid message of the expected kind."""


class AbortError(RunError):
    """A distributed run was aborted: a node died, stalled, or reported a fault. Names the node and step."""

    def __init__(self, node: str, step: int, reason: str) -> None:
        self.node, self.step, self.reason = node, step, reason
        super().__init__(f"run aborted at step {step}: {node}: {reason}")


EXIT_BAD_INPUT = 2  # a setup error: the input is refused before anything runs
EXIT_ABORTED = 3  # an aborted run, and a completed one that diverged
EXIT_INTERRUPTED = 130  # SIGINT, as a shell reports it


def failure(e: BaseException) -> tuple[int, str] | None:
    """The exit status and the one-line message an entry point gives for `e`; None for an error
    hybridlab did not raise on purpose (a bug: its traceback is the report)."""
    if isinstance(e, ConfigError):
        return EXIT_BAD_INPUT, f"hybridlab: error: {e}"
    if isinstance(e, AbortError):
        return EXIT_ABORTED, f"hybridlab: run aborted at step {e.step}: {e.node}: {e.reason}"
    if isinstance(e, HybridlabError):
        return EXIT_ABORTED, f"hybridlab: run failed: {e}"
    if isinstance(e, KeyboardInterrupt):
        return EXIT_INTERRUPTED, "hybridlab: interrupted"
    if isinstance(e, OSError):
        return EXIT_BAD_INPUT, f"hybridlab: error: {e.strerror or e}: {e.filename or ''}".rstrip(": ")
    return None


def exit_status(
    call: Callable[[], int], translate: Callable[[BaseException], HybridlabError | None] | None = None
) -> int:
    """`call()`'s exit status, or, if it raised an error hybridlab raises on purpose, that error's status
    with its one line on stderr (an entry point's last step: no traceback for a known failure).
    `translate` may name another error as one of hybridlab's (a zenoh error as a ConfigError)."""
    try:
        return call()
    except BaseException as e:
        known = failure(e)
        if known is None and translate is not None:
            mapped = translate(e)
            known = failure(mapped) if mapped is not None else None
        if known is None:
            raise
        print(known[1], file=sys.stderr)
        return known[0]
