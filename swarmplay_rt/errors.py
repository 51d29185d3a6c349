"""Errors an operator can act on.

Every bad input (a broken calibration or policy file, an illegal board, a bad CLI argument) raises
`InputError` with a message that says what was wrong and where; the CLI turns it into exit code 2
and one line on standard error.
"""


class InputError(Exception):
    """A user-supplied input (file, argument, board) is invalid. The message is shown to the operator."""

    def __init__(self, message: str, *, source: str | None = None) -> None:
        self.source = source
        message = " ".join(message.split())  # always one line, whatever a library's message holds
        super().__init__(f"{source}: {message}" if source else message)
