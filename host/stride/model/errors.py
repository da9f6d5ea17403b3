"""The one error type of the model pipeline: its message names the offending element."""


class ModelError(ValueError):
    pass
