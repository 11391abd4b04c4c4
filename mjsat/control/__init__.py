"""Controllers, independent of any plant's internals."""

from mjsat.control.base import Controller, ZeroTorque

__all__ = ["Controller", "ZeroTorque"]
