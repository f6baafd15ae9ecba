"""Command line: ``wingopt solve | reproduce | infer``.  Only this layer prints."""
from .commands import main

__all__ = ["main"]
