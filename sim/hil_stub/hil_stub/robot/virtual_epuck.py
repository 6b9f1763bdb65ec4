"""One virtual e-puck: the real firmware core (host port) wired to its body in the world, its
paced and faulted serial link behind a pty, and the Tiny bootloader it passes through on every
power-on and reset. With the Python world, step() is called once per physics step by the stub's
sim thread; with the native world (hil_stub.native) the link, firmware stepping and drive run
in native code and the stub calls after_steps() once per chunk of steps for the bootloader."""
from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np

from ..physics.drive import Body, Drive
from ..world import model as m
from .bootloader import FlashLog, TinyBootloader
from .firmware import TICK_S, Firmware
from .link import Link
from .pty_port import PtyPort

ACC_REST = (2048, 2048, 2848)   # raw 12-bit, flat on the floor: 0 g on x, y; ~800 counts = 1 g on z


class VirtualEpuck:
    def __init__(self, spec: m.Robot, world: m.World, run_dir: Path | None, seed: int,
                 renderer, lib_path=None, native=None):
        self.spec = spec
        self.id = spec.id
        self.name = spec.name
        self.rng = random.Random(seed)
        self.nprng = np.random.default_rng(seed)
        self.drive = Drive(spec.odometry or world.odometry, self.rng)
        self.faults = m.Faults(**vars(spec.faults or world.faults))
        self.native = None                # (native world, robot index) with the native world
        self.profile = None               # the link profile (native world)
        if native is None:
            self.body = Body(*spec.start)
            self.link = Link(world.link.baud, world.link.bits_per_byte, self.faults, self.rng)
        else:
            from ..native import NativeBody, NativeLink
            w, d = native, self.drive
            i = w.add_robot(*spec.start, d.dR, d.dL, d.dB, list(spec.colour),
                            world.link.baud / world.link.bits_per_byte, seed)
            self.native = (w, i)
            self.body = NativeBody(w, i)
            self.link = NativeLink(w, i, self.faults)
            from .profiles import load_profile
            self.profile = load_profile(spec.link_profile or world.link.profile)
            p = self.profile
            w.set_radio(i, p.throughput, p.latency_ms, p.jitter_ms, p.packet_bytes, p.buffer_bytes)
        self.flash = FlashLog()
        self.boot = TinyBootloader(world.link.boot_window, world.link.byte_timeout, self.flash)
        self._renderer = renderer     # (robot, request dict) -> wire bytes
        self.fw = Firmware(render=self._render, lib_path=lib_path)
        if self.native:                     # frames are rendered natively from now on
            self.native[0].attach_firmware(self.native[1], str(self.fw.path), self.fw.h.value)
        self.fw.set_selector(spec.selector)
        self.fw.set_acc(*ACC_REST)
        self.fw.set_camera_orientation(spec.camera_orientation)
        if self.native:
            self.native[0].set_camera_orientation(self.native[1], spec.camera_orientation)
            self.native[0].set_ir_offsets(self.native[1], list(spec.ir_offsets), list(spec.ir_gains))
        self.pty = PtyPort(run_dir / f"robot{spec.id}.tty" if run_dir else None)
        self.run_dir = run_dir
        self.boot_tx = bytearray()    # bootloader replies waiting for the UART
        self._last_steps = (0, 0)
        self.reopen_at: float | None = None
        self.boots = 0
        self.resets = 0
        self.render_errors = 0
        self._frames = 0

    @property
    def frames(self) -> int:
        """Camera frames rendered for this robot's firmware."""
        return self.native[0].frames(self.native[1]) if self.native else self._frames

    # --- life cycle ---------------------------------------------------------------------
    def start(self, t: float) -> str:
        """Power-on: pty up, bootloader window, then the firmware boots."""
        dev = self.pty.open()
        self.enter_bootloader(t)
        return dev

    def enter_bootloader(self, t: float) -> None:
        """Power-on or reset: the Tiny bootloader's window starts at sim time t."""
        self.boot.start(t)
        if self.native:
            self.native[0].enter_bootloader(self.native[1])

    def faults_changed(self) -> None:
        if self.native:
            self.link.push_faults()

    def close(self) -> None:
        self.pty.close()
        if self.native:
            self.native[0].detach_firmware(self.native[1])
        self.fw.close()

    def _boot_firmware(self) -> None:
        self.fw.power_on()
        self.fw.set_selector(self.spec.selector)
        self.fw.set_acc(*ACC_REST)
        self._last_steps = self.fw.steps()
        self.boots += 1
        if self.native:
            self.native[0].firmware_booted(self.native[1])

    def _render(self, req: dict) -> bytes:
        try:
            data = self._renderer(self, req)
            self._frames += 1
            return data
        except Exception:           # a renderer bug must not take the firmware down
            self.render_errors += 1
            bpp = 2 if req["mode"] == 1 else 1
            return b"\x80" * (req["width"] * req["height"] * bpp)

    # --- per physics step ---------------------------------------------------------------
    def step(self, t: float, dt: float, ticks: int) -> None:
        link = self.link
        if self.faults.frozen:
            link.to_robot(t, dt)            # bytes arrive and are lost
            link.tx_budget(dt)
            link.from_robot(b"", t, 1)
            return
        if link.rx.q:
            rx = link.to_robot(t, dt)
        else:                               # idle line: nothing to deliver, one byte banked
            link.rx.credit = 1.0
            rx = b""
        boot = self.boot
        if boot.state != "off":
            boot_now = False
            for b in rx:
                reply, boot_now = boot.feed(b, t)
                self.boot_tx += reply
                if boot_now:
                    break
            if not boot_now:
                boot_now = boot.poll(t)
            if boot_now:
                self._boot_firmware()
        else:
            fw = self.fw
            if rx:
                fw.uart_in(rx)
            fw.run(ticks)
            if fw.reset_requested():
                self.resets += 1
                self.boot_tx += fw.uart_out(4096)   # what the firmware queued before RESET()
                boot.start(t)
            else:
                steps = fw.steps()
                last = self._last_steps
                if steps != last:
                    self._last_steps = steps
                    self.drive.advance(self.body, steps[0] - last[0], steps[1] - last[1])
        budget = link.tx_budget(dt)
        out = b""
        if budget:
            if self.boot_tx:
                out = bytes(self.boot_tx[:budget])
                del self.boot_tx[:budget]
            if len(out) < budget and boot.state == "off":
                out += self.fw.uart_out(budget - len(out))
        link.from_robot(out, t, budget)

    # --- native world: once per chunk of physics steps ------------------------------------
    def after_steps(self, t: float, resets: list[float]) -> None:
        """Bootloader work for the chunk ending at t: firmware resets seen in the chunk (their
        sim times), bytes the bootloader received, its replies and its timeout."""
        w, i = self.native
        if self.faults.frozen:              # firmware and bootloader halt alike
            return
        for tr in resets:
            self.resets += 1
            self.boot.start(tr)
        if not w.in_bootloader(i):
            return
        boot_now = False
        for b in w.take_boot_rx(i):
            reply, boot_now = self.boot.feed(b, t)
            if reply:
                w.push_boot_tx(i, bytes(reply))
            if boot_now:
                break
        if not boot_now:
            boot_now = self.boot.poll(t)
        if boot_now:
            self._boot_firmware()

    def set_ir(self, readings: list[tuple[int, int]]) -> None:
        for i, (amb, refl) in enumerate(readings):
            self.fw.set_ir(i, amb, min(4095, round(refl * self.spec.ir_gains[i]) + self.spec.ir_offsets[i]))

    def io(self, t: float, readable: bool = True) -> None:
        """Exchange bytes with the pty (read only when `readable`, i.e. poll said so); reopen
        it after a hang-up when due."""
        if not self.pty.up:
            if self.reopen_at is not None and t >= self.reopen_at:
                self.reopen_at = None
                self.pty.open()
            else:
                self.link.to_host(t)   # nobody connected: what the robot sends is lost
                return
        data = self.pty.read() if readable else b""
        if data:
            self.link.from_host(data, t)
        out = self.link.to_host(t)
        if out:
            self.pty.write(out)

    def hang_up(self, t: float, duration: float | None) -> None:
        """Close the pty now; reopen (new device, same symlink) after `duration` sim s, or
        never if None."""
        self.pty.close()
        self.link.clear()
        self.reopen_at = None if duration is None else t + duration

    def write_flash_dump(self) -> Path | None:
        if self.run_dir is None:
            return None
        p = self.run_dir / f"robot{self.id}.flash.json"
        tmp = p.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.flash.to_json(), indent=1))
        tmp.replace(p)
        return p

    def status(self) -> dict:
        s = self.link.stats
        return {"id": self.id, "name": self.name, "device": self.pty.device if self.pty.up else None,
                "x": self.body.x, "z": self.body.z, "heading": self.body.phi,
                "bootloader": self.boot.state, "boots": self.boots, "resets": self.resets,
                "frames": self.frames, "faults": dict(vars(self.faults)),
                "leds": self.fw.leds(), "watchdog_trips": self.fw.watchdog_trips(),
                "speeds": self.fw.speeds(),
                "link": {"profile": self.profile.name if self.profile else "ideal", "to_robot": s.to_robot, "to_host": s.to_host, "corrupted": s.corrupted,
                         "dropped": s.dropped, "pty_overflow": self.pty.overflow}}

    @staticmethod
    def ticks_for(dt: float) -> int:
        return max(1, round(dt / TICK_S))
