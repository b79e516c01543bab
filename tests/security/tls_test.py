#!/usr/bin/env python3
"""TLS tests of rheovaned ([server] tls_cert / tls_key), on loopback, bounded in count and time.

A self-signed certificate for 127.0.0.1 and localhost is made with `openssl req -x509` in a temp
dir, and the daemon on the emulated rig is started with it. Checks:
  - an https JSON-RPC call with a token is answered (Python ssl trusting that certificate only),
    one without a token gets 401;
  - plain http to the TLS port gets no HTTP or JSON-RPC answer, and the daemon keeps serving;
  - the CLI with --cafile (or RHEOVANE_CAFILE) works over https:// (and `watch` over wss://),
    without it refuses with a message about the certificate and --cafile;
  - a wss:// WebSocket upgrade with the token works and answers a JSON-RPC call;
  - the config errors: one of the two keys alone, a missing file, a key of another certificate.
"""
import argparse
import base64
import json
import os
import socket
import ssl
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.error
import urllib.request

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rheovane_testlib import DaemonProcess  # noqa: E402
from access_test import ws_recv, ws_send  # noqa: E402

ARGS = None


def make_cert(directory, name):
    """A self-signed EC certificate for 127.0.0.1 / localhost: (cert path, key path)."""
    cert, key = os.path.join(directory, name + "-cert.pem"), os.path.join(directory, name + "-key.pem")
    subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
                    "-keyout", key, "-out", cert, "-days", "2", "-subj", "/CN=127.0.0.1",
                    "-addext", "subjectAltName=IP:127.0.0.1,DNS:localhost"],
                   check=True, capture_output=True, timeout=30)
    return cert, key


class TlsDaemon(DaemonProcess):
    def __init__(self, tmp, server_config, tokens_file, expect_start=True):
        config = os.path.join(tmp, "rheovaned-tls.toml")
        with open(config, "w") as f:
            f.write(f'[auth]\ntokens_file = "{tokens_file}"\n[server]\n{server_config}')
        cmd = [ARGS.daemon, "--emulate", os.path.join(ARGS.source_dir, "scenes", "surrogate-steel.toml"), "--config",
               config, "--port", "0", "--runs-dir", os.path.join(tmp, "runs"), "--log-level", "warn",
               "--token-file", os.path.join(tmp, "local-token")]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if expect_start:
            self.await_listening()


class Tls(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmpdir = tempfile.TemporaryDirectory(prefix="rheovane-tls-")
        cls.tmp = cls.tmpdir.name
        cls.cert, cls.key = make_cert(cls.tmp, "daemon")
        cls.tokens_file = os.path.join(cls.tmp, "tokens")
        out = subprocess.run([ARGS.daemon, "token", "add", "tls-op", "--role", "operator", "--tokens", cls.tokens_file],
                             capture_output=True, text=True, check=True, timeout=30).stdout
        cls.token = out.strip().splitlines()[-1]
        cls.d = TlsDaemon(cls.tmp, f'tls_cert = "{cls.cert}"\ntls_key = "{cls.key}"\n', cls.tokens_file)
        cls.port = int(cls.d.url.rsplit(":", 1)[1])
        cls.trust = ssl.create_default_context(cafile=cls.cert)

    @classmethod
    def tearDownClass(cls):
        cls.d.stop()
        cls.tmpdir.cleanup()

    def https_rpc(self, method, token=None, host="127.0.0.1"):
        body = json.dumps({"jsonrpc": "2.0", "id": 1, "method": method, "params": {}}).encode()
        headers = {"Content-Type": "application/json"}
        if token:
            headers["Authorization"] = "Bearer " + token
        req = urllib.request.Request(f"https://{host}:{self.port}/rpc", data=body, headers=headers, method="POST")
        try:
            with urllib.request.urlopen(req, timeout=20, context=self.trust) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as e:
            return e.code, e.read().decode(errors="replace")

    def test_daemon_announces_https(self):
        self.assertTrue(self.d.url.startswith("https://127.0.0.1:"), self.d.url)

    def test_https_call_with_a_token_is_answered(self):
        status, reply = self.https_rpc("sweep.status", self.token)
        self.assertEqual(status, 200)
        self.assertIn("state", reply["result"])
        status, reply = self.https_rpc("rig.status", self.token, host="localhost")
        self.assertEqual(status, 200)
        self.assertIn("result", reply)

    def test_https_call_without_a_token_is_refused(self):
        status, text = self.https_rpc("sweep.status")
        self.assertEqual(status, 401)
        self.assertIn("Authorization: Bearer", text)

    def test_plain_http_gets_no_answer_and_the_daemon_keeps_serving(self):
        body = json.dumps({"jsonrpc": "2.0", "id": 1, "method": "sweep.status"})
        request = (f"POST /rpc HTTP/1.1\r\nHost: 127.0.0.1:{self.port}\r\nAuthorization: Bearer {self.token}\r\n"
                   f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n{body}")
        received = b""
        with socket.create_connection(("127.0.0.1", self.port), timeout=10) as sock:
            sock.sendall(request.encode())
            while True:  # until the daemon closes; the socket's 10 s timeout bounds each wait
                try:
                    chunk = sock.recv(4096)
                except ConnectionResetError:
                    break
                except TimeoutError:
                    self.fail("the TLS port kept a plain-http connection open for 10 s")
                if not chunk:
                    break
                received += chunk
        self.assertFalse(received.startswith(b"HTTP/"), received[:80])
        self.assertNotIn(b"jsonrpc", received)
        status, reply = self.https_rpc("sweep.status", self.token)
        self.assertEqual(status, 200)
        self.assertIn("result", reply)

    def cli(self, *args, env_extra=None, host="127.0.0.1"):
        env = {k: v for k, v in os.environ.items() if k not in ("RHEOVANE_CAFILE", "RHEOVANE_TOKEN", "RHEOVANE_URL")}
        env.update(env_extra or {})
        return subprocess.run([ARGS.cli, "--url", f"https://{host}:{self.port}", "--token", self.token, *args],
                              capture_output=True, text=True, timeout=30, env=env)

    def test_cli_trusts_the_certificate_given_with_cafile(self):
        r = self.cli("--cafile", self.cert, "status")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("rheovaned at https://127.0.0.1", r.stdout)
        r = self.cli("status", env_extra={"RHEOVANE_CAFILE": self.cert}, host="localhost")
        self.assertEqual(r.returncode, 0, r.stderr)

    def test_cli_without_cafile_refuses_the_self_signed_certificate(self):
        r = self.cli("status")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("certificate", r.stderr)
        self.assertIn("--cafile", r.stderr)
        self.assertNotIn("rheovaned at https", r.stdout)

    def test_cli_refuses_a_certificate_signed_by_another(self):
        other_cert, _ = make_cert(self.tmp, "other")
        r = self.cli("--cafile", other_cert, "status")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("not trusted", r.stderr)

    def test_cli_watch_streams_over_wss(self):
        r = self.cli("--cafile", self.cert, "watch", "--duration", "1")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("watching", r.stdout)
        r = self.cli("watch", "--duration", "1")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("--cafile", r.stderr)

    def test_wss_upgrade_with_a_token_works(self):
        raw = socket.create_connection(("127.0.0.1", self.port), timeout=10)
        with self.trust.wrap_socket(raw, server_hostname="127.0.0.1") as sock:
            key = base64.b64encode(os.urandom(16)).decode()
            sock.sendall((f"GET /ws HTTP/1.1\r\nHost: 127.0.0.1:{self.port}\r\nUpgrade: websocket\r\n"
                          f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                          f"Authorization: Bearer {self.token}\r\n\r\n").encode())
            head = b""
            while b"\r\n\r\n" not in head:
                chunk = sock.recv(1)
                if not chunk:
                    break
                head += chunk
            self.assertTrue(head.startswith(b"HTTP/1.1 101"), head[:80])
            ws_send(sock, json.dumps({"jsonrpc": "2.0", "id": 7, "method": "sweep.status"}))
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:  # rig.state notifications may come first
                message = json.loads(ws_recv(sock))
                if message.get("id") == 7:
                    break
            self.assertIn("state", message["result"])


class TlsConfig(unittest.TestCase):
    """A wrong [server] tls_* setting stops the start with the file and the fix named."""

    def refused(self, server_config):
        with tempfile.TemporaryDirectory(prefix="rheovane-tls-cfg-") as tmp:
            tokens = os.path.join(tmp, "tokens")
            subprocess.run([ARGS.daemon, "token", "add", "a", "--role", "admin", "--tokens", tokens],
                           capture_output=True, check=True, timeout=30)
            server_config = server_config.replace("TMP", tmp)
            if "CERT" in server_config or "KEY" in server_config:
                cert, key = make_cert(tmp, "one")
                _, other_key = make_cert(tmp, "two")
                server_config = server_config.replace("CERT", cert).replace("OTHERKEY", other_key).replace("KEY", key)
            d = TlsDaemon(tmp, server_config, tokens, expect_start=False)
            out, err = d.proc.communicate(timeout=30)
            self.assertNotEqual(d.proc.returncode, 0)
            self.assertNotIn("listening on", out)
            return err

    def test_a_certificate_without_its_key_is_refused(self):
        err = self.refused('tls_cert = "CERT"\n')
        self.assertIn("tls_cert but no tls_key", err)

    def test_a_missing_certificate_file_is_named(self):
        err = self.refused('tls_cert = "TMP/no-such-cert.pem"\ntls_key = "KEY"\n')
        self.assertIn("no-such-cert.pem", err)
        self.assertIn("cannot read the certificate", err)

    def test_a_file_that_is_not_pem_is_named(self):
        err = self.refused('tls_cert = "CERT"\ntls_key = "TMP/tokens"\n')
        self.assertIn("tokens", err)
        self.assertIn("not a PEM private key", err)

    def test_a_key_of_another_certificate_is_refused(self):
        err = self.refused('tls_cert = "CERT"\ntls_key = "OTHERKEY"\n')
        self.assertIn("two-key.pem", err)
        self.assertIn("does not belong to the certificate", err)


def main():
    global ARGS
    ap = argparse.ArgumentParser()
    ap.add_argument("--daemon", required=True)
    ap.add_argument("--cli", required=True)
    ap.add_argument("--source-dir", required=True)
    ARGS, rest = ap.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)


if __name__ == "__main__":
    main()
