"""Helpers for the reliability tests: rheovane-rig in its own process, a lab config pointed at it,
rheovaned started and killed, a separate SCPI client, JSON-RPC over HTTP. Loopback only."""
import json
import os
import signal
import socket
import subprocess
import time
import urllib.request
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from rheovane_testlib import auth_headers, local_token  # noqa: E402


class Rig:
    """rheovane-rig SCENE: the virtual instruments, in a process of their own (as the lab's are)."""

    def __init__(self, exe, scene):
        self.proc = subprocess.Popen([exe, scene], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        if not line.startswith("{"):
            self.proc.kill()
            raise RuntimeError("rheovane-rig did not start: " + line + self.proc.stderr.read())
        self.info = json.loads(line)
        self.endpoints = self.info["endpoints"]

    def config(self, runs_dir, guard=None, extra=""):
        """The [rig] section a lab would write, pointed at the virtual instruments."""
        ep, laser = self.endpoints, self.info["laser"]
        cal = ", ".join(f"[{f}, {g}]" for f, g in self.info["shaker_calibration_mm_per_vpp"])
        text = f"""[storage]
runs_dir = "{runs_dir}"
[log]
level = "info"
[rig]
description = "reliability test rig"
[rig.shaker]
address = "{ep['shaker']}"
dialect = "keysight-33500b"
calibration = [{cal}]
[rig.supply]
address = "{ep['supply']}"
dialect = "rigol-dp832"
[rig.laser]
device = "{ep['laser'][len('serial://'):]}"
measuring_range_mm = {laser['measuring_range_mm']}
reference_mm = {laser['reference_mm']}
[rig.encoder]
address = "{ep['encoder']}"
node = {self.info['encoder']['node']}
"""
        if guard:
            text += f'[deadman]\nguard = "{guard}"\n'
        return text + extra

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.proc.stdout.close()
        self.proc.stderr.close()


class Scpi:
    """A separate SCPI client on the instrument's raw socket (not the daemon's drivers)."""

    def __init__(self, address, timeout=2.0):
        host, port = address[len("tcp://"):].split(":")
        self.sock = socket.create_connection((host, int(port)), timeout=timeout)
        self.buf = b""

    def send(self, cmd):
        self.sock.sendall(cmd.encode() + b"\n")

    def query(self, cmd):
        self.sock.sendall(cmd.encode() + b"\n")
        while b"\n" not in self.buf:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise EOFError("instrument closed the connection")
            self.buf += chunk
        line, self.buf = self.buf.split(b"\n", 1)
        return line.decode().strip()

    def close(self):
        self.sock.close()


def outputs(rig):
    """(generator OUTP1? reply, supply OUTP? CH1 reply), each read on a fresh connection."""
    fg, psu = Scpi(rig.endpoints["shaker"]), Scpi(rig.endpoints["supply"])
    try:
        return fg.query(":OUTP1?"), psu.query(":OUTP? CH1")
    finally:
        fg.close()
        psu.close()


class Daemon:
    def __init__(self, exe, args, env=None):
        self.proc = subprocess.Popen([exe, "--port", "0"] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, env=env)
        line = self.proc.stdout.readline()
        if "listening on" not in line:
            self.proc.kill()
            raise RuntimeError("rheovaned did not start: " + line + self.proc.stderr.read())
        self.url = line.split()[3]

    def call(self, method, params=None, timeout=10):
        body = {"jsonrpc": "2.0", "id": 1, "method": method}
        if params is not None:
            body["params"] = params
        req = urllib.request.Request(self.url + "/rpc", data=json.dumps(body).encode(),
                                     headers=auth_headers(self.url))
        with urllib.request.urlopen(req, timeout=timeout) as r:
            reply = json.loads(r.read())
        if "error" in reply:
            raise RuntimeError(f"{method}: {reply['error']}")
        return reply["result"]

    def kill9(self):
        """SIGKILL; returns the moment it was sent (the guard may act before wait() returns)."""
        killed = time.monotonic()
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()
        self.proc.stdout.close()
        self.proc.stderr.close()  # the guard holds its copy of the stderr pipe until it exits
        return killed

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        try:
            rc = self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise
        err = self.proc.stderr.read()
        self.proc.stdout.close()
        self.proc.stderr.close()
        return rc, err


def wait_for(what, predicate, timeout, poll=0.01):
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(poll)


def guard_lines(runs_dir):
    path = os.path.join(runs_dir, "deadman.jsonl")
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [json.loads(l) for l in f if l.strip()]
