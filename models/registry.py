"""A registry of classes by a name they carry: the built-in ones fixed, others added and
taken out again (scenario kinds by ``kind``, realism phenomena by ``section``)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Generic, TypeVar

__all__ = ["Registry"]

T = TypeVar("T", bound=type)


class Registry(dict[str, T], Generic[T]):
    """``{name: class}`` in registration order.

    Args:
      key: the class attribute that names it (``kind``, ``section``).
      what: how errors call one, for example "a scenario kind needs a 'kind' name".
      built_in: the classes that are always there.
      fixed: how errors say a built-in name, ``{name}`` in it.
    """

    def __init__(self, key: str, what: str, built_in: Iterable[T], fixed: str) -> None:
        super().__init__((getattr(cls, key), cls) for cls in built_in)
        self.key, self.what, self.fixed = key, what, fixed
        self.built_in = tuple(self)

    def register(self, cls: T) -> T:
        """Adds ``cls`` by its name; ``ValueError`` when it has none or it is taken."""
        name = getattr(cls, self.key, None)
        if not isinstance(name, str) or name in self:
            raise ValueError(f"{cls.__name__}: {self.what} of its own")
        self[name] = cls
        return cls

    def unregister(self, name: str) -> None:
        """Takes a registered class out again; the built-in ones stay."""
        if name in self.built_in:
            raise ValueError(self.fixed.format(name=name))
        del self[name]
