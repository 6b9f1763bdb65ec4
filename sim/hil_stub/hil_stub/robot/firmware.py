"""ctypes binding of the firmware host port (firmware/epuck_dspic/hal/host/epuck_host.h): one
Firmware object is one robot's real firmware core with its fake hardware. Time unit: ticks of
100 us. The library comes from MAS_FIRMWARE_LIB or the default build path."""
from __future__ import annotations

import ctypes as C
import os
from pathlib import Path

TICK_S = 100e-6


class CamReq(C.Structure):
    _fields_ = [("mode", C.c_uint8), ("width", C.c_uint16), ("height", C.c_uint16),
                ("zoom", C.c_uint16), ("x0", C.c_int16), ("y0", C.c_int16)]


FRAME_FN = C.CFUNCTYPE(None, C.c_void_p, C.POINTER(CamReq), C.POINTER(C.c_uint8), C.c_size_t)


class FirmwareMissing(RuntimeError):
    pass


def library_path() -> Path:
    env = os.environ.get("MAS_FIRMWARE_LIB")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[4] / "firmware" / "epuck_dspic" / "build" / "host" / "libepuck_fw_host.so"


_lib = None


def load_library(path: str | Path | None = None):
    """Load (once) and declare the host-port functions; FirmwareMissing if it is not built."""
    global _lib
    if _lib is not None:
        return _lib
    p = Path(path) if path else library_path()
    if not p.exists():
        raise FirmwareMissing(f"firmware host library not found at {p}: run `make -C firmware/epuck_dspic hostlib`")
    lib = C.CDLL(str(p))
    lib.path = p
    H = C.c_void_p
    sig = {
        "epuck_host_new": (H, []), "epuck_host_free": (None, [H]), "epuck_host_power_on": (None, [H]),
        "epuck_host_rx_space": (C.c_size_t, [H]),
        "epuck_host_uart_in": (C.c_size_t, [H, C.c_char_p, C.c_size_t]),
        "epuck_host_uart_out": (C.c_size_t, [H, C.c_void_p, C.c_size_t]),
        "epuck_host_tx_pending": (C.c_size_t, [H]), "epuck_host_run": (None, [H, C.c_uint32]),
        "epuck_host_time_ticks": (C.c_uint64, [H]),
        "epuck_host_set_ir": (None, [H, C.c_uint, C.c_uint16, C.c_uint16]),
        "epuck_host_set_selector": (None, [H, C.c_uint8]),
        "epuck_host_set_acc": (None, [H, C.c_int16, C.c_int16, C.c_int16]),
        "epuck_host_set_camera": (None, [H, FRAME_FN, C.c_void_p]),
        "epuck_host_motor_steps": (C.c_int64, [H, C.c_int]),
        "epuck_host_motor_phase": (C.c_uint8, [H, C.c_int]),
        "epuck_host_motor_speed": (C.c_int16, [H, C.c_int]),
        "epuck_host_leds": (C.c_uint16, [H]), "epuck_host_reset_requested": (C.c_int, [H]),
        "epuck_host_watchdog_trips": (C.c_uint32, [H]),
        "epuck_host_set_camera_orientation": (C.c_int, [H, C.c_uint8]),
    }
    for name, (res, args) in sig.items():
        fn = getattr(lib, name)
        fn.restype = res
        fn.argtypes = args
    _lib = lib
    return lib


class Firmware:
    """One firmware instance. Camera frames are produced by `render(req_dict) -> bytes`."""

    def __init__(self, render=None, lib_path=None):
        self.lib = load_library(lib_path)
        self.path = self.lib.path         # the native world drives the same library
        self.h = self.lib.epuck_host_new()
        if not self.h:
            raise MemoryError("epuck_host_new failed")
        self.h = C.c_void_p(self.h)     # converted once: these calls run every physics step
        lib = self.lib
        self._run, self._out, self._in = lib.epuck_host_run, lib.epuck_host_uart_out, lib.epuck_host_uart_in
        self._steps, self._reset = lib.epuck_host_motor_steps, lib.epuck_host_reset_requested
        self._buf = C.create_string_buffer(4096)
        self._render = render
        self._cb = FRAME_FN(self._frame)   # kept alive as long as the robot
        self.frames = 0
        self.lib.epuck_host_set_camera(self.h, self._cb, None)

    def _frame(self, _user, req_p, dst, n):
        r = req_p.contents
        req = {"mode": r.mode, "width": r.width, "height": r.height, "zoom": r.zoom, "x0": r.x0, "y0": r.y0}
        data = self._render(req) if self._render else b"\x80" * n
        k = min(n, len(data))
        C.memmove(dst, data, k)
        self.frames += 1

    def close(self):
        if self.h is not None:
            self.lib.epuck_host_free(self.h)
            self.h = None

    def power_on(self):
        self.lib.epuck_host_power_on(self.h)

    def run(self, ticks: int):
        self._run(self.h, ticks)

    def rx_space(self) -> int:
        return self.lib.epuck_host_rx_space(self.h)

    def uart_in(self, data: bytes) -> int:
        return self._in(self.h, data, len(data)) if data else 0

    def uart_out(self, limit: int) -> bytes:
        n = self._out(self.h, self._buf, min(limit, 4096))
        return self._buf.raw[:n] if n else b""

    def tx_pending(self) -> int:
        return self.lib.epuck_host_tx_pending(self.h)

    def steps(self) -> tuple[int, int]:
        f, h = self._steps, self.h
        return f(h, 0), f(h, 1)

    def speeds(self) -> tuple[int, int]:
        f = self.lib.epuck_host_motor_speed
        return f(self.h, 0), f(self.h, 1)

    def set_ir(self, sensor: int, ambient: int, reflected: int):
        self.lib.epuck_host_set_ir(self.h, sensor, ambient, reflected)

    def set_selector(self, pos: int):
        self.lib.epuck_host_set_selector(self.h, pos)

    def set_acc(self, x: int, y: int, z: int):
        self.lib.epuck_host_set_acc(self.h, x, y, z)

    def set_camera_orientation(self, o: int) -> None:
        if self.lib.epuck_host_set_camera_orientation(self.h, o) != 0:
            raise ValueError(f"camera orientation {o}: 0..3")

    def leds(self) -> int:
        return self.lib.epuck_host_leds(self.h)

    def reset_requested(self) -> bool:
        return bool(self._reset(self.h))

    def ticks(self) -> int:
        return self.lib.epuck_host_time_ticks(self.h)

    def watchdog_trips(self) -> int:
        return self.lib.epuck_host_watchdog_trips(self.h)
