"""``ltsc launch``: the node graph as separate processes, supervised.

Each node runs in its own process and process group (so a Ctrl-C in the terminal reaches
the launcher only, which forwards it once to every node), with
``--ros-args -r __ns:=/<namespace> --params-file <its defaults YAML> [--params-file FILE…]``
and the few ``-p`` overrides the options ask for (scenario, input source, profile). All
topic and service names in the nodes are relative, so the namespace moves the whole graph.

Supervision: Ctrl-C or SIGTERM → SIGINT to every node, then SIGTERM, then SIGKILL for a node
that does not stop within the timeout. A node that dies on its own stops all the others,
with a message naming it and its exit code, and the launcher exits non-zero. If the launcher
itself is killed, the kernel sends SIGTERM to the nodes (``PR_SET_PDEATHSIG``).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import importlib
import os
import re
import select
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import TextIO

from ltsc_control.cli.environment import find_executable, ros_wheels_environment
from ltsc_control.cli.errors import CliError
from ltsc_control.nodes.description import NodeDescription

DEFAULT_NAMESPACE = "ltsc"

#: The node modules of the graph, in start order; each exports ``DESCRIPTION``
#: (``ltsc_control.nodes.description.NodeDescription``). The ROS 2 launch file reads it too.
GRAPH_MODULES = (
    "ltsc_ftsensor_sim.ftsensor_sim_node",
    "ltsc_control.nodes.controller_node",
    "ltsc_control.nodes.state_node",
    "ltsc_gui_bridge.gui_bridge_node",
)
# Nodes `ltsc launch` does not start but `ltsc params` and `ltsc run` know: the force/torque
# path to a real sensor (docs/ftsensor.md).
OPTIONAL_MODULES = (
    "ltsc_ftsensor_sim.wrench_filter_node",
    "ltsc_ftsensor_sim.netft_rdt_node",
)
# What the launch options set, in the nodes that declare the parameter.
SCENARIO_PARAMETER = "scenario_file"  # --scenario (ScenarioParams)
INPUT_SOURCE_PARAMETER = "input_source"  # --input-source (the handle simulator)
PROFILE_PARAMETER = "profile_file"  # --profile (the handle simulator)
GUI_NODE = "gui_bridge"  # with it, the virtual handle is the default force source


@functools.cache
def _descriptions(modules: tuple[str, ...]) -> tuple[NodeDescription, ...]:
    descriptions = []
    for module in modules:
        description = getattr(importlib.import_module(module), "DESCRIPTION", None)
        if not isinstance(description, NodeDescription):
            raise CliError(f"{module}: has no DESCRIPTION (a NodeDescription)")
        descriptions.append(description)
    return tuple(descriptions)


def graph() -> tuple[NodeDescription, ...]:
    """The nodes' descriptions, in start order (imports the node modules on first call)."""
    return _descriptions(GRAPH_MODULES)


def known_nodes() -> tuple[NodeDescription, ...]:
    """Every ltsc node: the graph's, then the optional ones (:data:`OPTIONAL_MODULES`)."""
    return graph() + _descriptions(OPTIONAL_MODULES)


def node_description(name: str) -> NodeDescription:
    """The graph node called ``name`` (its node or executable name)."""
    for node in graph():
        if name in (node.name, node.executable):
            return node
    raise CliError(f"unknown node {name!r}; nodes: {', '.join(n.name for n in graph())}")


def input_sources() -> tuple[str, ...]:
    """The handle simulator's input sources (the choices of its ``input_source``)."""
    for node in graph():
        for info in node.parameters():
            if info.name == INPUT_SOURCE_PARAMETER and info.choices is not None:
                return tuple(str(c) for c in info.choices)
    return ()


def launch_overrides(
    node: NodeDescription,
    *,
    scenario: str | None = None,
    input_source: str | None = None,
    profile: str | None = None,
) -> list[tuple[str, str]]:
    """(parameter, value) the launch options set in ``node``: each only where the node
    declares that parameter. ``ltsc launch`` and the ROS 2 launch file both use it."""
    wanted = (
        (SCENARIO_PARAMETER, scenario),
        (INPUT_SOURCE_PARAMETER, input_source),
        (PROFILE_PARAMETER, profile),
    )
    return [(name, value) for name, value in wanted if value and node.declares(name)]


def normalize_namespace(namespace: str) -> str:
    """``ltsc`` → ``/ltsc``; ``""`` or ``/`` → ``/``; raises on a name ROS would refuse."""
    stripped = namespace.strip("/")
    if not stripped:
        return "/"
    for token in stripped.split("/"):
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", token):
            raise CliError(
                f"namespace {namespace!r}: each part must be letters, digits and '_', "
                "not starting with a digit"
            )
    return "/" + stripped


def select_nodes(only: Sequence[str] | None) -> list[NodeDescription]:
    """The nodes named in ``only`` (node or executable names, comma lists allowed), in
    graph order; all of them for None."""
    nodes = graph()
    if not only:
        return list(nodes)
    wanted = [name.strip() for item in only for name in item.split(",") if name.strip()]
    known = {node.name: node for node in nodes} | {node.executable: node for node in nodes}
    unknown = [name for name in wanted if name not in known]
    if unknown:
        raise CliError(
            f"--only: unknown node {unknown[0]!r}; nodes: {', '.join(n.name for n in nodes)}"
        )
    chosen = {known[name].name for name in wanted}
    return [node for node in nodes if node.name in chosen]


def _existing_file(path: Path, what: str) -> Path:
    resolved = path.expanduser().resolve()
    if not resolved.is_file():
        raise CliError(f"{what}: no such file: {path}")
    return resolved


@dataclass(frozen=True)
class LaunchConfig:
    """What ``ltsc launch`` was asked for (files already checked and absolute)."""

    nodes: tuple[NodeDescription, ...]
    namespace: str = "/" + DEFAULT_NAMESPACE
    params_files: tuple[Path, ...] = ()
    scenario: Path | None = None
    input_source: str | None = None
    profile: Path | None = None

    @classmethod
    def from_options(
        cls,
        *,
        only: Sequence[str] | None = None,
        namespace: str = DEFAULT_NAMESPACE,
        params_files: Sequence[str | Path] = (),
        scenario: str | Path | None = None,
        input_source: str | None = None,
        profile: str | Path | None = None,
    ) -> LaunchConfig:
        sources = input_sources()
        if input_source is not None and input_source not in sources:
            raise CliError(
                f"--input-source: must be one of {', '.join(sources)}, got {input_source!r}"
            )
        nodes = tuple(select_nodes(only))
        if (
            input_source is None
            and profile is None
            and not params_files
            and any(node.name == GUI_NODE for node in nodes)
        ):
            input_source = "topic"  # with the GUI, its virtual handle is the force source
        return cls(
            nodes=nodes,
            namespace=normalize_namespace(namespace),
            params_files=tuple(_existing_file(Path(p), "--params") for p in params_files),
            scenario=_existing_file(Path(scenario), "--scenario") if scenario else None,
            input_source=input_source,
            profile=_existing_file(Path(profile), "--profile") if profile else None,
        )


def defaults_file(node: NodeDescription) -> Path | None:
    """The node's defaults YAML (checkout or share folder), None if it is not there."""
    from ltsc_control.resources import ResourceNotFoundError, resource_path

    try:
        return resource_path(node.package, node.defaults_file)
    except ResourceNotFoundError:
        return None


def ros_arguments(node: NodeDescription, config: LaunchConfig) -> list[str]:
    """``--ros-args …`` for ``node``: namespace, parameter files, then ``-p`` overrides
    (later entries win in rcl, so the overrides beat the files)."""
    args = ["--ros-args", "-r", f"__ns:={config.namespace}"]
    defaults = defaults_file(node)
    if defaults is not None:
        args += ["--params-file", str(defaults)]
    for extra in config.params_files:
        args += ["--params-file", str(extra)]
    overrides = launch_overrides(
        node,
        scenario=str(config.scenario) if config.scenario is not None else None,
        input_source=config.input_source,
        profile=str(config.profile) if config.profile is not None else None,
    )
    for name, value in overrides:
        args += ["-p", f"{name}:={_yaml_string(value)}"]
    return args


def _yaml_string(value: str) -> str:
    """A ``-p name:=value`` value that rcl reads as a string (paths, words like ``on``)."""
    return "'" + value.replace("'", "''") + "'"


@dataclass(frozen=True)
class ChildSpec:
    """A process to start: a display name and its argument vector."""

    name: str
    argv: tuple[str, ...]
    label: str = ""  # e.g. "ltsc_control controller_node", for messages


def build_children(config: LaunchConfig) -> list[ChildSpec]:
    """The processes of the graph; raises if an executable does not exist."""
    children = []
    for node in config.nodes:
        executable = find_executable(node.package, node.executable)
        children.append(
            ChildSpec(
                name=node.name,
                argv=tuple(executable.command(ros_arguments(node, config))),
                label=f"{node.package} {node.executable}",
            )
        )
    return children


def missing_defaults(config: LaunchConfig) -> list[NodeDescription]:
    """Nodes whose defaults YAML is not installed (they start with built-in defaults)."""
    return [node for node in config.nodes if defaults_file(node) is None]


try:
    _PRCTL: Callable[..., int] | None = ctypes.CDLL(None, use_errno=True).prctl
except (OSError, AttributeError):  # not Linux
    _PRCTL = None
_PR_SET_PDEATHSIG = 1


def _set_parent_death_signal() -> None:
    """In the child, between fork and exec: SIGTERM when the launcher dies (Linux)."""
    if _PRCTL is not None:
        _PRCTL(_PR_SET_PDEATHSIG, signal.SIGTERM)


def describe_exit(returncode: int) -> str:
    """``exit code 3`` or ``signal SIGKILL`` for a Popen return code."""
    if returncode < 0:
        try:
            return f"signal {signal.Signals(-returncode).name}"
        except ValueError:
            return f"signal {-returncode}"
    return f"exit code {returncode}"


@dataclass
class _Running:
    spec: ChildSpec
    process: subprocess.Popen[bytes]
    returncode: int | None = None
    reported: bool = False


@dataclass
class Launcher:
    """Starts ``children`` and supervises them until a stop request, a deadline or a death."""

    children: Sequence[ChildSpec]
    env: Mapping[str, str] | None = None
    stop_timeout: float = 10.0  # s from SIGINT to SIGTERM, and again to SIGKILL
    log: TextIO = field(default_factory=lambda: sys.stderr)
    _running: list[_Running] = field(default_factory=list, init=False)
    _stop_signal: int | None = field(default=None, init=False)
    _signals_seen: int = field(default=0, init=False)

    def _say(self, text: str) -> None:
        print(f"ltsc launch: {text}", file=self.log, flush=True)

    def start(self) -> None:
        env = ros_wheels_environment(self.env)
        for spec in self.children:
            try:
                process = subprocess.Popen(
                    list(spec.argv),
                    env=env,
                    process_group=0,
                    preexec_fn=_set_parent_death_signal,  # before any thread starts
                )
            except OSError as exc:
                self._say(f"cannot start {spec.name} ({spec.label}): {exc}")
                self.stop()
                raise CliError(f"cannot start {spec.name}: {exc}") from exc
            self._running.append(_Running(spec, process))
        started = ", ".join(f"{r.spec.name} (pid {r.process.pid})" for r in self._running)
        self._say(f"started {started}")

    @property
    def pids(self) -> dict[str, int]:
        return {r.spec.name: r.process.pid for r in self._running}

    def _poll(self) -> list[_Running]:
        """Children that have exited since the last poll."""
        exited = []
        for child in self._running:
            if child.returncode is None:
                code = child.process.poll()
                if code is not None:
                    child.returncode = code
                    exited.append(child)
        return exited

    def _alive(self) -> list[_Running]:
        self._poll()
        return [c for c in self._running if c.returncode is None]

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        if signum in (signal.SIGINT, signal.SIGTERM):
            self._signals_seen += 1
            if self._stop_signal is None:
                self._stop_signal = signum

    def supervise(
        self,
        *,
        duration: float | None = None,
        on_tick: Callable[[], None] | None = None,
        tick_period: float = 0.5,
    ) -> int:
        """Wait for a stop request (SIGINT/SIGTERM), ``duration`` seconds, or a child's death;
        then stop everything. Returns 0 after a clean requested stop, 1 otherwise.
        ``on_tick`` (if given) is called about every ``tick_period`` seconds meanwhile."""
        read_fd, write_fd = os.pipe()
        os.set_blocking(read_fd, False)
        os.set_blocking(write_fd, False)
        previous = {
            sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGCHLD)
        }
        old_wakeup = signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
        try:
            signal.signal(signal.SIGINT, self._on_signal)
            signal.signal(signal.SIGTERM, self._on_signal)
            signal.signal(signal.SIGCHLD, lambda _s, _f: None)  # only to wake the select
            return self._supervise_loop(read_fd, duration, on_tick, tick_period)
        finally:
            signal.set_wakeup_fd(old_wakeup)
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            os.close(read_fd)
            os.close(write_fd)

    def _supervise_loop(
        self,
        read_fd: int,
        duration: float | None,
        on_tick: Callable[[], None] | None,
        tick_period: float,
    ) -> int:
        deadline = None if duration is None else time.monotonic() + duration
        while True:
            exited = self._poll()
            if exited:
                first = exited[0]
                first.reported = True
                assert first.returncode is not None
                self._say(
                    f"node {first.spec.name!r} ({first.spec.label}, pid {first.process.pid}) "
                    f"exited unexpectedly with {describe_exit(first.returncode)}; "
                    "stopping the other nodes"
                )
                self.stop()
                return 1
            if self._stop_signal is not None:
                name = signal.Signals(self._stop_signal).name
                self._say(f"{name} received: stopping all nodes")
                return self.stop()
            now = time.monotonic()
            if deadline is not None and now >= deadline:
                self._say(f"duration of {duration:g} s reached: stopping all nodes")
                return self.stop()
            timeout = tick_period if on_tick is not None else None
            if deadline is not None:
                timeout = min(deadline - now, timeout) if timeout is not None else deadline - now
            readable, _, _ = select.select([read_fd], [], [], timeout)
            if readable:
                try:
                    while os.read(read_fd, 512):
                        pass
                except BlockingIOError:
                    pass
            if on_tick is not None:
                on_tick()

    def _signal_alive(self, sig: int) -> None:
        for child in self._alive():
            with contextlib.suppress(ProcessLookupError):
                os.kill(child.process.pid, sig)

    def _wait_all(self, timeout: float, escalate_on_second_signal: bool = True) -> bool:
        end = time.monotonic() + timeout
        signals_before = self._signals_seen
        while self._alive():
            if escalate_on_second_signal and self._signals_seen > signals_before:
                return False  # the user insists: escalate now
            remaining = end - time.monotonic()
            if remaining <= 0:
                return False
            for child in self._alive():
                with contextlib.suppress(subprocess.TimeoutExpired):
                    child.process.wait(timeout=min(remaining, 0.05))
                break
        return True

    def stop(self) -> int:
        """Stop every running child (SIGINT → SIGTERM → SIGKILL) and report each exit.
        Returns 0 if every child that was still running stopped cleanly, else 1."""
        was_alive = {id(c) for c in self._alive()}
        clean = True
        for sig, timeout in ((signal.SIGINT, self.stop_timeout), (signal.SIGTERM, 3.0)):
            if not self._alive():
                break
            self._signal_alive(sig)
            if self._wait_all(timeout):
                break
            names = ", ".join(c.spec.name for c in self._alive())
            self._say(f"{names} still running after {signal.Signals(sig).name}; escalating")
            clean = False
        for child in self._alive():
            child.process.kill()
            child.process.wait()
            clean = False
        self._poll()
        for child in self._running:
            if child.reported or child.returncode is None:
                continue
            child.reported = True
            if id(child) in was_alive and child.returncode in (0, -signal.SIGINT):
                continue
            clean = False
            self._say(f"node {child.spec.name!r} stopped with {describe_exit(child.returncode)}")
        return 0 if clean else 1


def launch(
    config: LaunchConfig, *, duration: float | None = None, log: TextIO | None = None
) -> int:
    """Start the graph of ``config`` and supervise it (the ``ltsc launch`` command)."""
    out = log if log is not None else sys.stderr
    for node in missing_defaults(config):
        print(
            f"ltsc launch: warning: {node.name}: {node.defaults_file} not found in "
            f"{node.package}; it starts with its built-in defaults",
            file=out,
        )
    launcher = Launcher(build_children(config), log=out)
    print(f"ltsc launch: namespace {config.namespace}", file=out, flush=True)
    launcher.start()
    return launcher.supervise(duration=duration)
