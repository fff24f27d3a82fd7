"""The one error type for bad user input."""


class InputError(ValueError):
    """Bad input from a user or a file; ``field`` names the offending argument or key."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message
