"""The two kinds of failure hybridlab reports (as mosaik does): setup errors and run errors.

Library code raises these; only the command-line entry point turns them into a one-line message and an
exit code.
"""

from __future__ import annotations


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
