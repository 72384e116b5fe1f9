"""The solver's status codes (scipy's ``solve_ivp`` convention, plus -2 and -3) and their messages."""

from __future__ import annotations

STATUS_RUNNING = 1
STATUS_SUCCESS = 0
STATUS_TOO_SMALL_STEP = -1
STATUS_MAX_STEPS = -2
STATUS_NOT_FINITE = -3

MESSAGES = {
    STATUS_SUCCESS: "The solver successfully reached the end of the integration interval.",
    STATUS_TOO_SMALL_STEP: "Required step size is less than spacing between numbers.",
    STATUS_MAX_STEPS: "Maximum number of steps reached.",
    STATUS_NOT_FINITE: "Non-finite state, derivative or error estimate.",
}
