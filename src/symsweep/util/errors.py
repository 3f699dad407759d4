"""One exception family, so the entry points can print a clean message and exit non-zero.

Every error that a user can cause (a bad file, a bad schema, a transform the frame cannot
have) is a :class:`SymsweepError`. The CLI catches exactly these and prints them without a
traceback; anything else is a bug and keeps its traceback.
"""


class SymsweepError(Exception):
    """A problem the user can fix; the message says what and how."""


class DataError(SymsweepError):
    """A trajectory file is missing, unreadable, or fails validation."""


class SchemaError(SymsweepError):
    """A field schema is malformed or does not match the data."""


class TransformError(SymsweepError):
    """A transform is unknown or does not fit the frame."""


class TrainingError(SymsweepError):
    """The discriminator could not be trained (for example the loss diverged)."""


class ConfigError(SymsweepError):
    """A setting is invalid, or asks for something this machine does not have (a GPU)."""
