"""Every transfer model, registered by name in the order of the paper's table.

Import order is registry order, so the imports are not sorted.
"""

# isort: off
from robobarista_core.learning.models import chance  # noqa: F401
from robobarista_core.learning.models import part_classifier  # noqa: F401
from robobarista_core.learning.models import ssvm  # noqa: F401
from robobarista_core.learning.models import lssvm  # noqa: F401
from robobarista_core.learning.models import similarity  # noqa: F401
from robobarista_core.learning.models import deep  # noqa: F401
from robobarista_core.learning.models import dme  # noqa: F401
# isort: on
