"""GPU runtime: context, shader loading, texture pool."""
from .runtime import GPURuntime, get_runtime

__all__ = ["GPURuntime", "get_runtime"]
