"""Synthetic pointer and key input through X11's XTEST extension, for scripted sessions of
the editor (the docs screenshot pans the canvas with it; the end-to-end test drags
the preview with it).  Linux with libX11 and libXtst only."""
from __future__ import annotations

import ctypes
import ctypes.util
import os

from ..errors import GPUError

__all__ = ["XPointer"]


class XPointer:
    """Move the pointer, press buttons and keys on ``$DISPLAY`` as a user would.

    Raises
    ------
    GPUError
        When libX11/libXtst are missing or the display cannot be opened.
    """

    def __init__(self, display: str | None = None):
        try:
            self._x11 = ctypes.CDLL(ctypes.util.find_library("X11") or "libX11.so.6")
            self._xtst = ctypes.CDLL(ctypes.util.find_library("Xtst") or "libXtst.so.6")
        except OSError as e:
            raise GPUError(f"synthetic input needs libX11 and libXtst ({e})") from None
        self._x11.XOpenDisplay.restype = ctypes.c_void_p
        self._x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
        self._x11.XFlush.argtypes = [ctypes.c_void_p]
        self._x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
        self._xtst.XTestFakeMotionEvent.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_ulong]
        self._xtst.XTestFakeButtonEvent.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_ulong]
        self._xtst.XTestFakeKeyEvent.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_ulong]
        self._x11.XStringToKeysym.restype = ctypes.c_ulong
        self._x11.XStringToKeysym.argtypes = [ctypes.c_char_p]
        self._x11.XKeysymToKeycode.restype = ctypes.c_ubyte
        self._x11.XKeysymToKeycode.argtypes = [ctypes.c_void_p, ctypes.c_ulong]
        name = display or os.environ.get("DISPLAY", "")
        self._d = self._x11.XOpenDisplay(name.encode())
        if not self._d:
            raise GPUError(f"cannot open display {name!r}")

    def move(self, x: float, y: float) -> None:
        """Put the pointer at screen pixel ``(x, y)``."""
        self._xtst.XTestFakeMotionEvent(self._d, -1, int(round(x)), int(round(y)), 0)
        self._x11.XFlush(self._d)

    def button(self, number: int, down: bool) -> None:
        """Press (``down``) or release a button: 1 left, 2 middle, 3 right, 4/5 wheel up/down."""
        self._xtst.XTestFakeButtonEvent(self._d, number, 1 if down else 0, 0)
        self._x11.XFlush(self._d)

    def key(self, name: str, down: bool) -> None:
        """Press or release a key by its X keysym name (``"z"``, ``"Control_L"``, ``"Delete"``)."""
        code = self._x11.XKeysymToKeycode(self._d, self._x11.XStringToKeysym(name.encode()))
        if not code:
            raise GPUError(f"no key {name!r} on this display")
        self._xtst.XTestFakeKeyEvent(self._d, code, 1 if down else 0, 0)
        self._x11.XFlush(self._d)

    def close(self) -> None:
        if self._d:
            self._x11.XCloseDisplay(self._d)
            self._d = None
