"""Backend names the parametrized suites run: the compiled kernel only where it is built."""

from taskqp import kernel

#: ``["kernel"]`` when the compiled extension imports (always after ``pip install``).
KERNEL = [kernel.NAME] if kernel.available() else []
