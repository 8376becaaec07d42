"""The exit codes of ``remp-app`` (one place; the README's command table lists them).

0 solved / ok, 1 ran but not solved (or not all objects found, or a plan is invalid),
2 bad input or usage, 3 robot or hardware fault.
"""
EXIT_OK = 0
EXIT_NOT_SOLVED = 1
EXIT_BAD_INPUT = 2
EXIT_ROBOT_FAULT = 3
