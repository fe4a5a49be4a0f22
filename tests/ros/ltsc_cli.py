"""``ltsc`` sub-commands as processes for the ROS tests (launcher and bag tests)."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import time
from pathlib import Path

from ros_graph import VENV_BIN, wait_until

STARTUP = 60.0  # s: generous, the machine is shared
STOP = 30.0  # s


class Launch:
    """One ``ltsc ...`` process with its output in a file; killed (whole group) at the end."""

    def __init__(self, args: list[str], env: dict[str, str], log: Path) -> None:
        self.log = log
        self.started = time.monotonic()
        with log.open("wb") as out:
            self.process = subprocess.Popen(
                [str(VENV_BIN / "ltsc"), *args],
                env=env,
                stdout=out,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )

    def output(self) -> str:
        return self.log.read_text(errors="replace")

    def pids(self) -> dict[str, int]:
        """Node name -> pid, from the launcher's 'started ...' line."""
        found = wait_until(
            lambda: re.search(r"ltsc launch: started (.*)", self.output()), STARTUP, "started"
        )
        return {name: int(pid) for name, pid in re.findall(r"(\w+) \(pid (\d+)\)", found[1])}

    def signal(self, sig: int) -> None:
        self.process.send_signal(sig)

    def wait(self, timeout: float = STOP) -> int:
        return self.process.wait(timeout=timeout)

    def kill(self) -> None:
        if self.process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait(timeout=10)


def gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    # A zombie still answers kill(0): it has exited, it just was not reaped yet.
    with contextlib.suppress(OSError):
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] == "Z"
    return True


class Commands:
    """The ``ltsc`` processes of one test: started with the graph's environment, killed at
    the end, their output printed if the test failed."""

    def __init__(self, env: dict[str, str], log_dir: Path) -> None:
        self.env = env
        self.log_dir = log_dir
        self.started: list[Launch] = []

    def __call__(self, *args: str) -> Launch:
        launch = Launch(list(args), self.env, self.log_dir / f"ltsc-{len(self.started)}.log")
        self.started.append(launch)
        return launch

    def close(self, *, failed: bool) -> None:
        for launch in self.started:
            launch.kill()
            if failed:
                print(f"----- ltsc {launch.process.args[1:]} -----\n{launch.output()[-20000:]}")
