"""EGL devices of this machine, listed without creating a GL context.

Batch workers pin one device each (``INKGRAPH_EGL_DEVICE``, read by
:class:`~inkgraph.gpu.runtime.GPURuntime`) before their first context exists.  The
indices are those of ``eglQueryDevicesEXT``, the same list glcontext's
``device_index`` picks from.  Mesa's software rasteriser (llvmpipe) shows up as a
device with ``EGL_MESA_device_software``; it is not a GPU.
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass

__all__ = ["EGLDevice", "egl_devices", "gpu_devices", "device_for_slot"]

_EGL_EXTENSIONS = 0x3055
_EGL_DRM_DEVICE_FILE_EXT = 0x3233
_MAX_DEVICES = 64


@dataclass(frozen=True)
class EGLDevice:
    """One EGL device: its index, whether it is a software rasteriser, its DRM node."""

    index: int
    software: bool
    drm_file: str | None = None
    extensions: tuple[str, ...] = ()

    def __str__(self) -> str:
        kind = "software" if self.software else "GPU"
        where = f" {self.drm_file}" if self.drm_file else ""
        return f"EGL device {self.index} ({kind}{where})"


def egl_devices() -> list[EGLDevice]:
    """Every EGL device, in ``eglQueryDevicesEXT`` order; ``[]`` without EGL.

    Loads ``libEGL.so.1`` through ctypes and asks it for its devices; no display is
    initialised and no context is made, so this is safe before forking.
    """
    try:
        egl = ctypes.CDLL("libEGL.so.1")
    except OSError:
        return []
    get_proc = egl.eglGetProcAddress
    get_proc.restype = ctypes.c_void_p
    get_proc.argtypes = [ctypes.c_char_p]
    query_devices = get_proc(b"eglQueryDevicesEXT")
    query_string = get_proc(b"eglQueryDeviceStringEXT")
    if not query_devices:
        return []
    QueryDevices = ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_int))
    QueryString = ctypes.CFUNCTYPE(ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int)
    handles = (ctypes.c_void_p * _MAX_DEVICES)()
    count = ctypes.c_int(0)
    if not QueryDevices(query_devices)(_MAX_DEVICES, handles, ctypes.byref(count)):
        return []
    qs = QueryString(query_string) if query_string else None
    out = []
    for i in range(count.value):
        exts: tuple[str, ...] = ()
        drm = None
        if qs is not None:
            raw = qs(handles[i], _EGL_EXTENSIONS)
            exts = tuple(raw.decode("ascii", "replace").split()) if raw else ()
            if "EGL_EXT_device_drm" in exts:
                f = qs(handles[i], _EGL_DRM_DEVICE_FILE_EXT)
                drm = f.decode("ascii", "replace") if f else None
        out.append(EGLDevice(i, "EGL_MESA_device_software" in exts, drm, exts))
    return out


def gpu_devices(devices: list[EGLDevice] | None = None) -> list[EGLDevice]:
    """The hardware devices among ``devices`` (default: this machine's)."""
    return [d for d in (egl_devices() if devices is None else devices) if not d.software]


def device_for_slot(slot: int, devices: list[EGLDevice] | None = None) -> EGLDevice | None:
    """The GPU that the ``slot``-th worker on a machine renders on (round robin).

    ``None`` when the machine has no GPU: the worker keeps EGL's default device.
    """
    gpus = gpu_devices(devices)
    return gpus[slot % len(gpus)] if gpus else None
