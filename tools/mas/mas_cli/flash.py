"""Upload an Intel HEX to e-pucks over their Bluetooth serial links with the stock Tiny
bootloader protocol: reset, 0xC1 handshake answered by 'q' 'K', 101-byte row packets each
acknowledged 'K' (or 'N' on a checksum error), then the end packet."""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Callable

import termios

import serial

from .hexfile import Row, end_packet

HANDSHAKE = 0xC1
ACK, NACK = b"K", b"N"


class FlashError(RuntimeError):
    pass


@dataclass
class FlashOptions:
    reset_command: bool = True        # send "R\r" so a running sercom firmware resets itself
    reset_wait_s: float = 30.0        # how long to keep knocking with 0xC1 (press reset by hand meanwhile)
    knock_interval_s: float = 0.05    # epuckupload: not more often than every 50 ms
    ack_timeout_s: float = 1.0        # the bootloader's own per-byte timeout is ~1.1 s
    packet_retries: int = 3           # re-sends of one packet answered 'N'
    attempts: int = 3                 # whole sessions (reset + handshake + rows)
    success_light_s: float = 2.0


def _read_exact(port: serial.Serial, n: int, timeout: float) -> bytes:
    deadline = time.monotonic() + timeout
    buf = b""
    while len(buf) < n and time.monotonic() < deadline:
        port.timeout = max(0.0, min(0.05, deadline - time.monotonic()))
        buf += port.read(n - len(buf))
    return buf


def handshake(port: serial.Serial, opts: FlashOptions, log: Callable[[str], None]) -> None:
    """Knock with 0xC1 until the bootloader answers 'q' then 'K'."""
    port.reset_input_buffer()
    if opts.reset_command:
        # End any partial line, then ask a sercom-compatible firmware to reset itself; knock only
        # once it has answered, so the knocks reach the bootloader and not the old program.
        port.write(b"\x00\r")
        port.flush()
        time.sleep(0.1)
        port.reset_input_buffer()
        port.write(b"R\r")
        port.flush()
        got = b""
        until = time.monotonic() + 1.0
        while b"r\r\n" not in got and time.monotonic() < until:
            got += _read_exact(port, 1, 0.05)
    start = time.monotonic()
    deadline = start + opts.reset_wait_s
    seen = b""
    told = False
    while time.monotonic() < deadline:
        port.write(bytes([HANDSHAKE]))
        port.flush()
        seen = (seen + _read_exact(port, 1, opts.knock_interval_s))[-64:]
        if b"qK" in seen:
            return
        if seen.endswith(b"q"):
            seen += _read_exact(port, 1, 0.2)
            if seen.endswith(b"qK"):
                return
        if not told and time.monotonic() - start > 2.0:
            log("waiting for the bootloader: press the robot's reset button if it does not restart")
            told = True
    raise FlashError(f"no bootloader answer within {opts.reset_wait_s:.0f} s (expected 'qK' after 0xC1)")


def send_rows(port: serial.Serial, rows: list[Row], opts: FlashOptions,
              progress: Callable[[int], None]) -> None:
    for row in rows:
        pkt = row.packet()
        for attempt in range(opts.packet_retries + 1):
            port.write(pkt)
            port.flush()
            ans = _read_exact(port, 1, opts.ack_timeout_s)
            if ans == ACK:
                break
            if ans == NACK and attempt < opts.packet_retries:
                continue
            what = "no answer" if not ans else f"answer {ans!r}"
            raise FlashError(f"row 0x{row.pc:05X}: {what} from the bootloader")
        progress(1)


def _open(device: str) -> serial.Serial:
    return serial.serial_for_url(device, baudrate=115200, timeout=0.05)


def flash_device(device: str | serial.Serial, rows: list[Row], opts: FlashOptions | None = None,
                 progress: Callable[[int], None] = lambda n: None,
                 log: Callable[[str], None] = print) -> int:
    """Flash one robot; returns the number of rows written. Retries whole sessions, also after
    the serial link is lost mid-upload (a Bluetooth or pty hang-up): the device is opened again
    for the next attempt. Raises FlashError naming the last failure once attempts run out."""
    opts = opts or FlashOptions()
    own = not isinstance(device, serial.Serial)
    port: serial.Serial | None = None if own else device
    last = "no attempt made"
    try:
        for attempt in range(1, opts.attempts + 1):
            sent = 0

            def count(n: int) -> None:
                nonlocal sent
                sent += n
                progress(n)
            try:
                if port is None:
                    port = _open(device)
                handshake(port, opts, log)
                send_rows(port, rows, opts, count)
                port.write(end_packet(opts.success_light_s))
                port.flush()
                return len(rows)
            except FlashError as e:
                last = str(e)
            except (serial.SerialException, OSError, termios.error) as e:
                last = f"serial link lost{' after %d rows' % sent if sent else ''}: {e}"
                if own and port is not None:
                    try:
                        port.close()
                    except (serial.SerialException, OSError, termios.error):
                        pass
                    port = None           # reopened by the next attempt
            if sent:
                progress(-sent)           # the next attempt sends every row again
            log(f"attempt {attempt}/{opts.attempts} failed: {last}")
            if attempt < opts.attempts:
                time.sleep(1.2)       # let the bootloader time out and start the old program
        raise FlashError(f"failed after {opts.attempts} attempt{'s' if opts.attempts != 1 else ''}; "
                         f"last: {last}")
    finally:
        if own and port is not None:
            try:
                port.close()
            except (serial.SerialException, OSError, termios.error):
                pass


def assign_ids(devices: list[str], robot_ids: list[int] | None = None, same_id: int | None = None,
               lab: list[dict] | None = None) -> dict[str, int]:
    """The robot id each device gets, in the devices' order: one of `robot_ids` (one per device),
    `same_id` (every device the same id: only when asked for) or a lab file's [[robots]] (id and
    device; `devices`, if given, picks some of them). ValueError on duplicates, a count that does
    not match, ids out of 0..65534, or no choice made."""
    given = [x is not None for x in (robot_ids, same_id, lab)]
    if sum(given) > 1:
        raise ValueError("give one of --robot-id, --same-id and --lab")
    if lab is not None:
        by_dev = {r["device"]: r["id"] for r in lab}
        unknown = [d for d in devices if d not in by_dev]
        if unknown:
            raise ValueError(f"{unknown[0]} is not a device of the lab file")
        devices = devices or list(by_dev)
        robot_ids = [by_dev[d] for d in devices]
    if not devices:
        raise ValueError("no device given")
    dup = next((d for i, d in enumerate(devices) if d in devices[:i]), None)
    if dup is not None:
        raise ValueError(f"device {dup} given twice")
    if same_id is not None:
        robot_ids = [same_id] * len(devices)
    elif robot_ids is None:
        raise ValueError("give each robot its id: --robot-id 1,2,3 (one per device, in order), --lab lab.toml "
                         "(each robot's id and device), or --same-id 0 to give every device the same id")
    elif len(robot_ids) != len(devices):
        raise ValueError(f"{len(robot_ids)} robot id{'s' if len(robot_ids) != 1 else ''} for "
                         f"{len(devices)} device{'s' if len(devices) != 1 else ''}: give one id per device")
    bad = next((i for i in robot_ids if not 0 <= i <= 65534), None)
    if bad is not None:
        raise ValueError(f"robot id {bad} is out of range 0..65534")
    if same_id is None:
        seen: dict[int, str] = {}
        for d, i in zip(devices, robot_ids):
            if i in seen:
                raise ValueError(f"robot id {i} given to both {seen[i]} and {d}: ids must differ "
                                 f"(--same-id to give every device the same id)")
            seen[i] = d
    return dict(zip(devices, robot_ids))


def flash_many(devices: list[str], rows: list[Row] | dict[str, list[Row]], opts: FlashOptions | None = None,
               show_progress: bool = True) -> dict[str, str]:
    """Flash several robots in parallel, each with its own rows ({device: rows}, e.g. its own
    robot id in the slot row) or all with the same; returns device -> 'ok' or the error message."""
    from tqdm import tqdm

    per = rows if isinstance(rows, dict) else {d: rows for d in devices}
    results: dict[str, str] = {}
    bars = {d: tqdm(total=len(per[d]), desc=d, unit="row", position=i, disable=not show_progress, leave=True)
            for i, d in enumerate(devices)}

    def one(dev: str) -> None:
        try:
            flash_device(dev, per[dev], opts, progress=bars[dev].update, log=lambda m: bars[dev].write(f"{dev}: {m}"))
            results[dev] = "ok"
        except (FlashError, serial.SerialException, OSError, termios.error) as e:
            results[dev] = str(e)

    threads = [threading.Thread(target=one, args=(d,), daemon=True) for d in devices]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for b in bars.values():
        b.close()
    return results
