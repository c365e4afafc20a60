"""A fake Dynamixel X-series bus behind a fake ``serial.Serial``: real Protocol 2.0 packets.

Only the outermost object is replaced: ``dynamixel_sdk``'s PortHandler opens ``serial.Serial``
and gets a :class:`FakeSerial`, which parses the instruction packets the SDK writes (header, byte
stuffing, CRC-16) and queues the status packets motors would answer. LeRobot's
``DynamixelMotorsBus``, the SDK's packet handlers and the teleoperator run unchanged above it.

Each :class:`FakeMotor` has a control-table memory (X-series addresses), EEPROM write protection
while torque is on, ``Homing_Offset`` and the ``Drive_Mode`` reverse bit applied to
``Present_Position`` and to ``Goal_Current`` (:meth:`FakeMotor.shaft_current`); the test moves the
motor by setting ``actual_ticks`` (the shaft position).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

INST_PING, INST_READ, INST_WRITE, INST_SYNC_READ, INST_SYNC_WRITE = 0x01, 0x02, 0x03, 0x82, 0x83
INST_STATUS = 0x55
BROADCAST_ID = 0xFE
ERR_ACCESS = 0x07  # Protocol 2.0 error number: writing EEPROM while torque is on, or a read-only item
HEADER = bytes([0xFF, 0xFF, 0xFD, 0x00])

# X-series control table (address, size) of the items the fake interprets.
ADDR_MODEL_NUMBER = (0, 2)
ADDR_FIRMWARE = (6, 1)
ADDR_ID = (7, 1)
ADDR_RETURN_DELAY_TIME = (9, 1)
ADDR_DRIVE_MODE = (10, 1)
ADDR_OPERATING_MODE = (11, 1)
ADDR_CURRENT_LIMIT = (38, 2)
ADDR_HOMING_OFFSET = (20, 4)
ADDR_TORQUE_ENABLE = (64, 1)
ADDR_GOAL_CURRENT = (102, 2)
ADDR_PRESENT_POSITION = (132, 4)
EEPROM_END = 64  # addresses below are EEPROM: writable with torque off only
TABLE_SIZE = 147


def _crc16_table() -> list[int]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else crc << 1
        table.append(crc & 0xFFFF)
    return table


CRC_TABLE = _crc16_table()


def crc16(data: bytes) -> int:
    """Dynamixel Protocol 2.0 CRC-16 (polynomial 0x8005, initial value 0, not reflected)."""
    crc = 0
    for byte in data:
        crc = ((crc << 8) ^ CRC_TABLE[((crc >> 8) ^ byte) & 0xFF]) & 0xFFFF
    return crc


def stuff(body: bytes) -> bytes:
    """Byte stuffing: 0xFF 0xFF 0xFD inside a packet gets an extra 0xFD."""
    out = bytearray()
    for byte in body:
        out.append(byte)
        if byte == 0xFD and out[-3:-1] == b"\xff\xff":
            out.append(0xFD)
    return bytes(out)


def unstuff(body: bytes) -> bytes:
    out = bytearray()
    i = 0
    while i < len(body):
        out.append(body[i])
        if body[i] == 0xFD and out[-3:-1] == b"\xff\xff" and i + 1 < len(body) and body[i + 1] == 0xFD:
            i += 1
        i += 1
    return bytes(out)


def status_packet(dxl_id: int, error: int, params: bytes, corrupt: bool = False) -> bytes:
    """A status packet (header, id, length, 0x55, error, params, CRC); ``corrupt`` flips the CRC."""
    body = stuff(bytes([INST_STATUS, error]) + params)
    length = len(body) + 2
    packet = HEADER + bytes([dxl_id, length & 0xFF, length >> 8]) + body
    crc = crc16(packet) ^ (0xFFFF if corrupt else 0)
    return packet + bytes([crc & 0xFF, crc >> 8])


def _signed(value: int, size: int) -> int:
    bits = 8 * size
    return value - (1 << bits) if value >= 1 << (bits - 1) else value


@dataclass
class FakeMotor:
    """One X-series motor: a control table plus the shaft position the test sets."""

    dxl_id: int
    model_number: int
    baudrate: int = 4_000_000
    actual_ticks: int = 2048
    firmware: int = 52
    current_limit: int = 2047  # Current_Limit's factory value (units of the model)
    memory: bytearray = field(default_factory=lambda: bytearray(TABLE_SIZE))

    def __post_init__(self):
        self.put(ADDR_MODEL_NUMBER, self.model_number)
        self.put(ADDR_FIRMWARE, self.firmware)
        self.put(ADDR_ID, self.dxl_id)
        self.put(ADDR_CURRENT_LIMIT, self.current_limit)
        self.put(ADDR_RETURN_DELAY_TIME, 250)  # X-series factory values: 500 us, position control
        self.put(ADDR_OPERATING_MODE, 3)

    def put(self, item: tuple[int, int], value: int) -> None:
        """Set a control-table item directly (what the motor holds, e.g. from the factory)."""
        address, size = item
        self.memory[address : address + size] = (value & ((1 << (8 * size)) - 1)).to_bytes(size, "little")

    def get(self, item: tuple[int, int], signed: bool = False) -> int:
        address, size = item
        value = int.from_bytes(self.memory[address : address + size], "little")
        return _signed(value, size) if signed else value

    @property
    def torque_enabled(self) -> bool:
        return bool(self.get(ADDR_TORQUE_ENABLE))

    def read(self, address: int, size: int) -> bytes:
        self.put(ADDR_PRESENT_POSITION, self.present_position())
        return bytes(self.memory[address : address + size])

    def write(self, address: int, data: bytes) -> int:
        """Write ``data`` at ``address``; returns the Protocol 2.0 error (0 or access error)."""
        if address < EEPROM_END and self.torque_enabled:
            return ERR_ACCESS
        if address <= ADDR_PRESENT_POSITION[0] < address + len(data) or address < ADDR_FIRMWARE[0] + 1:
            return ERR_ACCESS
        self.memory[address : address + len(data)] = data
        return 0

    def shaft_current(self) -> int:
        """Goal_Current as the shaft feels it (reversed if Drive_Mode bit 0), in the model's units."""
        direction = -1 if self.get(ADDR_DRIVE_MODE) & 1 else 1
        return direction * self.get(ADDR_GOAL_CURRENT, signed=True)

    def present_position(self) -> int:
        """Present_Position = (reversed if Drive_Mode bit 0) shaft position + Homing_Offset."""
        direction = -1 if self.get(ADDR_DRIVE_MODE) & 1 else 1
        return direction * self.actual_ticks + self.get(ADDR_HOMING_OFFSET, signed=True)


class FakeDynamixelBus:
    """Motors on one TTL bus; answers instruction packets with status packets.

    Faults: ``corrupt_sync_reads`` / ``silent_sync_reads`` count how many of the next sync reads
    get a bad CRC in the status packet of motor ``corrupt_id`` (the SDK reports RX_CORRUPT at once;
    the later motors' packets are still sent) or no answer at all (the SDK waits for its packet
    timeout); ``failed_sync_writes`` how many of the next sync writes the port fails to send (the
    SDK reports TX_FAIL). ``instructions`` logs ``(instruction, id, address)`` (a sync write: the
    broadcast id); :meth:`eeprom_writes` picks the writes to the EEPROM area from it.
    """

    def __init__(self, motors: list[FakeMotor]):
        self.motors = {m.dxl_id: m for m in motors}
        self.corrupt_sync_reads = 0
        self.corrupt_id = 4
        self.silent_sync_reads = 0
        self.failed_sync_writes = 0
        self.sync_reads = 0
        self.instructions: list[tuple[int, int, int]] = []
        self.lock = threading.Lock()

    def handle(self, packet: bytes, baudrate: int) -> bytes:
        """Status bytes in answer to one complete instruction packet (CRC already checked)."""
        dxl_id, instruction = packet[4], packet[7]
        params = unstuff(packet[8:-2])
        address = int.from_bytes(params[0:2], "little") if len(params) >= 2 else -1
        self.instructions.append((instruction, dxl_id, address))
        targets = [m for m in self.motors.values() if m.baudrate == baudrate]
        if instruction == INST_PING:
            return b"".join(
                status_packet(m.dxl_id, 0, m.model_number.to_bytes(2, "little") + bytes([m.firmware]))
                for m in targets
                if dxl_id in (m.dxl_id, BROADCAST_ID)
            )
        if instruction == INST_READ:
            size = int.from_bytes(params[2:4], "little")
            return b"".join(
                status_packet(m.dxl_id, 0, m.read(address, size)) for m in targets if m.dxl_id == dxl_id
            )
        if instruction == INST_WRITE:
            return b"".join(
                status_packet(m.dxl_id, m.write(address, params[2:]), b"")
                for m in targets
                if m.dxl_id == dxl_id
            )
        if instruction == INST_SYNC_READ:
            return self._sync_read(address, int.from_bytes(params[2:4], "little"), params[4:], targets)
        if instruction == INST_SYNC_WRITE:
            size = int.from_bytes(params[2:4], "little")
            by_id = {m.dxl_id: m for m in targets}
            for start in range(4, len(params), size + 1):
                motor = by_id.get(params[start])
                if motor is not None:
                    motor.write(address, params[start + 1 : start + 1 + size])
            return b""
        raise AssertionError(f"the fake bus does not implement instruction 0x{instruction:02x}")

    def eeprom_writes(self) -> list[tuple[int, int]]:
        """``(id, address)`` of every write (single or sync) below ``EEPROM_END`` so far."""
        writes = (INST_WRITE, INST_SYNC_WRITE)
        return [
            (i, address) for inst, i, address in self.instructions if inst in writes and address < EEPROM_END
        ]

    def _sync_read(self, address: int, size: int, ids: bytes, targets: list[FakeMotor]) -> bytes:
        self.sync_reads += 1
        if self.silent_sync_reads > 0:
            self.silent_sync_reads -= 1
            return b""
        corrupt = self.corrupt_sync_reads > 0
        self.corrupt_sync_reads -= int(corrupt)
        by_id = {m.dxl_id: m for m in targets}
        return b"".join(
            status_packet(i, 0, by_id[i].read(address, size), corrupt=corrupt and i == self.corrupt_id)
            for i in ids
            if i in by_id
        )


class FakeSerial:
    """What ``dynamixel_sdk.PortHandler`` needs of ``serial.Serial``, wired to a fake bus."""

    def __init__(self, bus: FakeDynamixelBus, port: str, baudrate: int, **_ignored):
        self.bus, self.port, self.baudrate = bus, port, baudrate
        self.is_open = True
        self._rx = bytearray()
        self._tx = bytearray()

    @property
    def in_waiting(self) -> int:
        return len(self._rx)

    def reset_input_buffer(self) -> None:
        self._rx.clear()

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self.is_open = False

    def read(self, size: int = 1) -> bytes:
        out = bytes(self._rx[:size])
        del self._rx[:size]
        return out

    def write(self, data) -> int:
        data = bytes(data)
        if self.bus.failed_sync_writes > 0 and data[:4] == HEADER and data[7] == INST_SYNC_WRITE:
            self.bus.failed_sync_writes -= 1
            return 0
        self._tx += data
        while len(self._tx) >= 7:
            start = self._tx.find(HEADER)
            if start < 0:
                self._tx.clear()
                break
            del self._tx[:start]
            if len(self._tx) < 7:
                break
            total = 7 + int.from_bytes(self._tx[5:7], "little")
            if len(self._tx) < total:
                break
            packet = bytes(self._tx[:total])
            del self._tx[:total]
            if crc16(packet[:-2]) != int.from_bytes(packet[-2:], "little"):
                continue  # a motor ignores a packet with a bad CRC
            with self.bus.lock:
                self._rx += self.bus.handle(packet, self.baudrate)
        return len(data)


def omy_l100_motors(**overrides: int) -> list[FakeMotor]:
    """The seven motors of an OMY-L100 (IDs 1-7; model numbers of LeRobot's table); ``overrides``
    maps ``"id<N>"`` to a different model number."""
    models = {1: 1110, 2: 1110, 3: 1110, 4: 1220, 5: 1220, 6: 1220, 7: 1210}
    for key, model in overrides.items():
        models[int(key.removeprefix("id"))] = model
    current_limits = {1110: 2047, 1220: 910, 1210: 910}  # XH540-W150, XC330-T288, XC330-T181
    return [
        FakeMotor(dxl_id, model, current_limit=current_limits.get(model, 2047))
        for dxl_id, model in models.items()
    ]
