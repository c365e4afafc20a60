"""RobotiqGripper against a real loopback socket server speaking the URCap protocol (port 63352's)."""

import socket
import socketserver
import threading

import pytest

from lerobot_ff.robots.ur_ff.robotiq import GripperError, RobotiqGripper
from tests.helpers.robots import wait_for


class URCapServer(socketserver.ThreadingTCPServer):
    """The URCap's ASCII protocol: SET VAR n -> ack; GET VAR -> VAR n. POS moves 20 counts per GET."""

    allow_reuse_address = True
    daemon_threads = True

    def __init__(self, activation_polls=2):
        super().__init__(("127.0.0.1", 0), Handler)
        self.vars = {"ACT": 0, "GTO": 0, "POS": 0, "SPE": 0, "FOR": 0, "STA": 0, "PRE": 0}
        self.commands = []
        self.activation_polls = activation_polls
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self.serve_forever, daemon=True)
        self.thread.start()

    @property
    def port(self):
        return self.server_address[1]

    def answer(self, line: str) -> str:
        with self.lock:
            self.commands.append(line)
            words = line.split()
            if len(words) == 3 and words[0] == "SET" and words[1] in self.vars:
                name, value = words[1], int(words[2])
                if name == "POS":
                    self.vars["PRE"] = value
                else:
                    self.vars[name] = value
                return "ack"
            if len(words) == 2 and words[0] == "GET" and words[1] in self.vars:
                name = words[1]
                if name == "STA" and self.vars["ACT"] == 1:
                    self.activation_polls -= 1
                    if self.activation_polls <= 0:
                        self.vars["STA"] = 3
                if name == "POS" and self.vars["GTO"] == 1 and self.vars["STA"] == 3:
                    position, target = self.vars["POS"], self.vars["PRE"]
                    self.vars["POS"] = position + max(-20, min(20, target - position))
                return f"{name} {self.vars[name]}"
            return "?"


class Handler(socketserver.StreamRequestHandler):
    def handle(self):
        for raw in self.rfile:
            self.wfile.write((self.server.answer(raw.decode().strip()) + "\n").encode())


@pytest.fixture
def server():
    server = URCapServer()
    yield server
    server.shutdown()
    server.server_close()


def test_activates_and_moves(server):
    gripper = RobotiqGripper("127.0.0.1", port=server.port, speed=200, force=80, poll_hz=200)
    gripper.connect()
    try:
        assert server.commands[:2] == ["GET STA", "SET ACT 1"]
        assert {"SET GTO 1", "SET SPE 200", "SET FOR 80"} <= set(server.commands)
        assert server.vars["STA"] == 3
        with server.lock:  # the URCap answers nothing meanwhile: a blocking move would wait here
            mover = threading.Thread(target=gripper.move, args=(0.5,))  # 127.5 -> 128 counts
            mover.start()
            mover.join(5.0)
            assert not mover.is_alive()  # non-blocking: returned before the gripper answered
        wait_for(lambda: "SET POS 128" in server.commands)
        wait_for(lambda: gripper.position() == pytest.approx(128 / 255))
        gripper.move(7.0)  # clipped to 1 = 255
        wait_for(lambda: gripper.position() == 1.0)
        assert "SET POS 255" in server.commands
    finally:
        gripper.disconnect()
    gripper.disconnect()  # idempotent


def test_already_active_gripper_is_not_reactivated(server):
    server.vars.update(ACT=1, STA=3, POS=40, PRE=40)
    gripper = RobotiqGripper("127.0.0.1", port=server.port)
    gripper.connect()
    gripper.disconnect()
    assert "SET ACT 1" not in server.commands
    assert gripper.position() == pytest.approx(40 / 255)


def test_activation_timeout(server):
    server.activation_polls = 10**9
    with pytest.raises(GripperError, match="STA 3"):
        RobotiqGripper("127.0.0.1", port=server.port, timeout_s=0.2).connect()


def test_unreachable_socket_names_host_and_port():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    with pytest.raises(GripperError, match=f"127.0.0.1:{port}"):
        RobotiqGripper("127.0.0.1", port=port, timeout_s=0.5).connect()


def test_lost_connection_surfaces_on_next_call(server):
    gripper = RobotiqGripper("127.0.0.1", port=server.port, poll_hz=100)
    gripper.connect()
    server.shutdown()
    server.server_close()
    gripper._socket.shutdown(socket.SHUT_RDWR)  # the URCap side goes away
    wait_for(lambda: gripper.error is not None)
    with pytest.raises(GripperError, match="failed"):
        gripper.position()
    gripper.disconnect()


def test_bad_reply_is_an_error(server):
    original = server.answer
    server.answer = lambda line: "nak" if line.startswith("SET GTO") else original(line)
    with pytest.raises(GripperError, match="expected 'ack'"):
        RobotiqGripper("127.0.0.1", port=server.port).connect()
