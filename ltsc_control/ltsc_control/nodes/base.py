"""Shared plumbing for ltsc nodes: parameters from dataclasses and a uniform ``main``.

Reusable by every ltsc node (controller, state, handle simulator, GUI bridge):

- :class:`DataclassParameters` declares one ROS parameter per field of one or more
  parameter dataclasses (``core.params.param`` fields), each with a ParameterDescriptor
  whose description carries the unit and the paper equation. Values from ``--params-file``
  / ``-p`` are validated at start-up (a bad one raises :class:`ParameterError` naming the
  parameter); later ``set_parameters`` requests are validated in an on-set callback that
  rejects a bad value with a reason naming the parameter. Accepted changes rebuild the
  dataclass instances and call ``on_change``.
- :func:`run_node` is a node's ``main``: ``rclpy.init``, build the node (a start-up error
  is logged as one clear line and the process exits with status 2), spin, and shut down
  cleanly on Ctrl-C / SIGTERM / external shutdown (``rclpy.try_shutdown``).

Example (a node with its own parameter dataclass)::

    class MyNode(LtscNode):
        def __init__(self) -> None:
            super().__init__("my_node")
            self.parameters = DataclassParameters(self, [MyParams])
            self.params = self.parameters.get(MyParams)

    def main(args=None) -> int:
        return run_node(MyNode, args)
"""

from __future__ import annotations

import gc
import os
import signal
import sys
import threading
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import Any, ClassVar, TypeVar

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown

from ltsc_control.conversions import (
    parameter_default,
    parameter_descriptor,
    parameter_type,
    parameter_type_name,
    python_value,
)
from ltsc_control.core.errors import LtscError, ParameterError
from ltsc_control.core.params import ParamInfo, describe, from_mapping
from ltsc_control.nodes.description import NodeDescription

P = TypeVar("P")

EXIT_STARTUP_ERROR = 2  # exit status of a node that refused to start (bad parameter, file)


class DataclassParameters:
    """ROS parameters of ``node`` declared from parameter dataclasses (see module docstring).

    classes: parameter dataclasses; a field name shared by two classes is one parameter
    feeding both. read_only: names that can only be set at start-up. on_change: called in
    the executor thread after an accepted set with the classes whose values changed.
    Raises ParameterError at construction if a start-up value is invalid.
    """

    def __init__(
        self,
        node: Node,
        classes: Sequence[type],
        *,
        read_only: Collection[str] = (),
        on_change: Callable[[set[type]], None] | None = None,
    ) -> None:
        self._node = node
        self._classes = tuple(classes)
        self._on_change = on_change
        self._lock = threading.Lock()
        self._infos: dict[str, ParamInfo] = {}
        self._owners: dict[str, list[type]] = {}
        for cls in self._classes:
            for info in describe(cls):
                self._infos.setdefault(info.name, info)
                self._owners.setdefault(info.name, []).append(cls)
        unknown = sorted(set(read_only) - set(self._infos))
        if unknown:
            raise ParameterError(f"{unknown[0]}: read-only parameter is not declared")
        for name, info in self._infos.items():
            self._declare(info, read_only=name in read_only)
        self._values: dict[str, Any] = {
            name: python_value(node.get_parameter(name).value) for name in self._infos
        }
        self._instances: dict[type, Any] = {
            cls: self._build(cls, self._values) for cls in self._classes
        }
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    @classmethod
    def of(
        cls,
        node: Node,
        description: NodeDescription,
        *,
        on_change: Callable[[set[type]], None] | None = None,
    ) -> DataclassParameters:
        """The parameters of ``description`` (its classes and read-only names) on ``node``."""
        return cls(
            node,
            description.parameter_classes,
            read_only=description.read_only,
            on_change=on_change,
        )

    def _declare(self, info: ParamInfo, *, read_only: bool) -> None:
        descriptor = parameter_descriptor(info, read_only=read_only)
        try:
            self._node.declare_parameter(info.name, parameter_default(info), descriptor)
        except InvalidParameterTypeException as exc:
            expected = parameter_type_name(parameter_type(info))
            unit = f" [{info.unit}]" if info.unit else ""
            raise ParameterError(f"{info.name}: expected {expected}{unit} ({exc})") from None
        except ParameterException as exc:
            raise ParameterError(f"{info.name}: {exc}") from None

    def _build(self, cls: type[P], values: Mapping[str, Any]) -> P:
        names = {info.name for info in describe(cls)}
        return from_mapping(cls, {k: v for k, v in values.items() if k in names})

    def _candidate(self, parameters: Sequence[Parameter]) -> tuple[dict[str, Any], set[type]]:
        values = dict(self._values)
        touched: set[type] = set()
        for parameter in parameters:
            if parameter.name in self._infos:
                values[parameter.name] = python_value(parameter.value)
                touched.update(self._owners[parameter.name])
        return values, touched

    def _validate(self, parameters: list[Parameter]) -> SetParametersResult:
        values, touched = self._candidate(parameters)
        try:
            for cls in touched:
                self._build(cls, values)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, parameters: list[Parameter]) -> None:
        values, touched = self._candidate(parameters)
        with self._lock:
            self._values = values
            for cls in touched:
                self._instances[cls] = self._build(cls, values)
        if touched and self._on_change is not None:
            self._on_change(touched)

    def get(self, cls: type[P]) -> P:
        """The current validated instance of ``cls`` (immutable; safe from any thread)."""
        with self._lock:
            instance: P = self._instances[cls]
        return instance

    @property
    def names(self) -> tuple[str, ...]:
        """Every declared parameter name, in declaration order."""
        return tuple(self._infos)


class LtscNode(Node):
    """A Node with the spin/close protocol that :func:`run_node` drives.

    Subclasses override :meth:`spin` (default: a SingleThreadedExecutor until shutdown) and
    :meth:`close` (stop own threads; called once before the node is destroyed).

    A subclass that sets ``HANDLES_SIGNALS = True`` gets Ctrl-C / SIGTERM as
    :attr:`shutdown_requested` instead of rclpy's handler shutting the context down under a
    running executor; its :meth:`spin` must wake up regularly (spin_once with a timeout) and
    return once the event is set. The node and its executors are then closed while the
    context is still valid, which the EventsExecutor needs (otherwise its C++ thread aborts
    the process). No exception is injected: a KeyboardInterrupt raised while the executor
    converts a message would surface as a pybind11 RuntimeError.
    """

    HANDLES_SIGNALS = False
    DESCRIPTION: ClassVar[NodeDescription | None] = None  # the node module's DESCRIPTION

    # rclpy's own methods, annotated for the type checker (rclpy leaves these unannotated).
    def get_logger(self) -> RcutilsLogger:
        """The node's logger."""
        logger: RcutilsLogger = Node.get_logger(self)
        return logger

    def destroy_node(self) -> None:
        """Destroy the node's entities and the node itself (rclpy's ``Node.destroy_node``)."""
        Node.destroy_node(self)

    def request_shutdown(self) -> None:
        """Ask :meth:`spin` to return (Ctrl-C / SIGTERM when HANDLES_SIGNALS is set)."""
        self.shutdown_requested.set()

    @property
    def shutdown_requested(self) -> threading.Event:
        """Set once a stop was asked for; a HANDLES_SIGNALS node's spin loop checks it."""
        event: threading.Event | None = getattr(self, "_ltsc_shutdown", None)
        if event is None:
            event = self._ltsc_shutdown = threading.Event()
        return event

    def spin(self) -> None:
        """Process callbacks until the context shuts down."""
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        try:
            executor.spin()
        finally:
            executor.shutdown(timeout_sec=1.0)

    def close(self) -> None:
        """Stop what the node started (threads, files); the default does nothing."""


def freeze_startup_objects() -> None:
    """Collect once, then move every object alive now out of the cyclic garbage collector.

    What exists when a node has been built (modules, numba's and rclpy's objects, the
    model) lives as long as the process; a full collection walks all of it (137 000 objects,
    ~50 ms, measured up to 155 ms in the running controller), which stalls a 1 kHz loop
    every few tens of seconds. Frozen, they are never walked; later objects are collected
    as usual (``gc.freeze``).
    """
    gc.collect()
    gc.freeze()


def _node_name(factory: Callable[[], LtscNode]) -> str:
    """The node's name for start-up errors: its DESCRIPTION's, else the factory's."""
    description = getattr(factory, "DESCRIPTION", None)
    if isinstance(description, NodeDescription):
        return description.name
    return str(getattr(factory, "__name__", "node"))


def run_node(factory: Callable[[], LtscNode], args: list[str] | None = None) -> int:
    """``main`` of an ltsc node: init, build, spin, clean shutdown. Returns the exit status.

    A :class:`LtscError` while building (bad parameter, unreadable file, bad model) is
    printed as ``<node>: cannot start: <reason>`` and gives exit status 2.
    """
    own_signals = bool(getattr(factory, "HANDLES_SIGNALS", False))
    node: LtscNode | None = None

    def on_signal(signum: int, frame: object) -> None:
        if node is None:  # still being built: stop right there
            raise KeyboardInterrupt
        node.request_shutdown()

    try:
        if own_signals:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
            signal.signal(signal.SIGINT, on_signal)
            signal.signal(signal.SIGTERM, on_signal)
        else:
            rclpy.init(args=args)
    except Exception as exc:  # e.g. a malformed --ros-args rule: rcl says what it could not parse
        name = _node_name(factory)
        print(f"[FATAL] {name}: cannot start: bad ROS arguments: {exc}", file=sys.stderr)
        return EXIT_STARTUP_ERROR
    try:
        try:
            node = factory()
        except LtscError as exc:
            name = _node_name(factory)
            print(f"[FATAL] {name}: cannot start: {exc}", file=sys.stderr, flush=True)
            return EXIT_STARTUP_ERROR
        freeze_startup_objects()
        node.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        try_shutdown()
    if own_signals and node is not None:
        # Everything is closed and flushed; skip interpreter finalization, where the
        # EventsExecutor's C++ destructor can still find its thread joinable and abort
        # ("terminate called without an active exception") after a clean stop.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
    return 0
