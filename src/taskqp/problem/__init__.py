"""The problem: a stack, its constraints and limits as rows and bounds (the layout).

:class:`ProblemLayout` (``problem/layout.py``) is the one code that turns them
into row buffers and bounds; the hard set (``hard.py``), the task rows
(``rows.py``) and the kernel's frame batch (``frame_rows.py``) are its parts.
"""

from __future__ import annotations

from .layout import LevelView, ProblemLayout

__all__ = ["LevelView", "ProblemLayout"]
