"""Every transfer model, registered by name in the order of the paper's table."""

from robobarista_core.learning.models import chance  # noqa: F401
