"""Transports: one module per kind of link, all behind :class:`~.base.Link`."""
from .base import Link, ThreadedLink
from .target import open_link, parse_target

__all__ = ["Link", "ThreadedLink", "open_link", "parse_target"]
