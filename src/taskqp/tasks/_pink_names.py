"""Pink's attribute names that taskqp spells otherwise: each read or write says the taskqp name.

Refused rather than aliased: taskqp has one name per quantity (``task.target``
on every task), and a write to an alias would have to copy Pink's semantics;
a silent new attribute (what a plain write would make) would leave the real
target unchanged.
"""

from __future__ import annotations

from typing import Any, NoReturn

from ..exceptions import WrongAttributeError


class PinkName:
    """Class attribute standing for Pink's name of an attribute: get and set raise.

    Args:
        ours: taskqp's attribute, e.g. ``"target"``.
        setter: How to set it, e.g. ``"set_target(pose)"``.
    """

    def __init__(self, ours: str, setter: str) -> None:
        self.ours = ours
        self.setter = setter
        self.name = ""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def _message(self, obj: Any) -> str:
        return (
            f"{type(obj).__name__} has no attribute {self.name!r} (Pink's name): taskqp "
            f"calls it {self.ours!r}; read task.{self.ours}, set it with task.{self.setter}"
        )

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self  # on the class: the descriptor itself (help(), introspection)
        raise WrongAttributeError(self._message(obj))

    def __set__(self, obj: Any, value: Any) -> NoReturn:
        raise WrongAttributeError(self._message(obj))
