"""The error types users see: bad input, an unreadable bag, and no answer from the ROS graph."""


class InputError(ValueError):
    """Bad input from a user or a file; ``field`` names the offending argument or key."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


class NoAnswer(Exception):
    """A ROS service, action server or topic did not answer within the caller's timeout."""


class BagError(ValueError):
    """A bag directory or storage file that cannot be read; the message names the file and the problem."""
