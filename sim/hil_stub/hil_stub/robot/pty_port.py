"""One robot's pseudo-terminal: raw mode, non-blocking master, a stable symlink
(<run_dir>/robotN.tty -> /dev/pts/K) that follows hang-ups and reconnects."""
from __future__ import annotations

import errno
import os
import termios
import tty
from pathlib import Path


class PtyPort:
    """The stub holds the master (its side of the link) and keeps one slave fd open so a client
    closing and reopening the device does not hang the link up. Invariant: `up` <=> fds valid."""

    def __init__(self, link_path: Path | None):
        self.link_path = link_path
        self.master = -1
        self._slave = -1
        self.device = ""
        self.up = False
        self.overflow = 0       # robot->host bytes the kernel refused (nobody reading)

    def open(self) -> str:
        master, slave = os.openpty()
        tty.setraw(slave, termios.TCSANOW)
        attrs = termios.tcgetattr(slave)
        attrs[3] &= ~termios.ECHO
        termios.tcsetattr(slave, termios.TCSANOW, attrs)
        os.set_blocking(master, False)
        self.master, self._slave = master, slave
        self.device = os.ttyname(slave)
        self.up = True
        if self.link_path is not None:
            tmp = self.link_path.with_name(self.link_path.name + ".new")
            try:
                tmp.unlink()
            except FileNotFoundError:
                pass
            os.symlink(self.device, tmp)
            os.replace(tmp, self.link_path)
        return self.device

    def close(self) -> None:
        """Hang up: both fds closed (a client's next read fails), the symlink removed."""
        if not self.up:
            return
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
        self.master = self._slave = -1
        self.up = False
        if self.link_path is not None:
            try:
                self.link_path.unlink()
            except FileNotFoundError:
                pass

    def read(self, limit: int = 4096) -> bytes:
        if not self.up:
            return b""
        try:
            return os.read(self.master, limit)
        except OSError as e:
            if e.errno in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EIO):
                return b""
            raise

    def write(self, data: bytes) -> int:
        """Write what the kernel takes; the rest is counted in `overflow` and lost, as on a
        radio link nobody listens to."""
        if not self.up or not data:
            return 0
        try:
            n = os.write(self.master, data)
        except OSError as e:
            if e.errno in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EIO):
                n = 0
            else:
                raise
        self.overflow += len(data) - n
        return n
