"""The operator token a local rheovaned wrote for its port (where the rheovane CLI finds it too).

Shared by the Python tests and benches that talk to the daemon over HTTP without the CLI."""
import os


def local_token(url):
    port = url.rsplit(":", 1)[1].split("/")[0]
    if os.environ.get("XDG_RUNTIME_DIR"):
        base = os.environ["XDG_RUNTIME_DIR"]
    else:
        base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.environ.get("HOME", "/tmp"), ".local", "state")
    with open(os.path.join(base, "rheovane", "token-" + port)) as f:
        return f.readline().strip()


def auth_headers(url):
    return {"Content-Type": "application/json", "Authorization": "Bearer " + local_token(url)}
