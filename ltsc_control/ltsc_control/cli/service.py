"""``ltsc service``: what ``ros2 service list / type / call`` do, with their syntax.

    ltsc service list [-t] [-c] [--include-hidden-services] [--spin-time S]
    ltsc service type NAME [--spin-time S]
    ltsc service call NAME TYPE ['YAML' | --stdin] [-r HZ] [--timeout S]

Names resolve against ``/`` as with ``ros2`` (the ``ltsc launch`` graph is under ``/ltsc``:
``ltsc service call /ltsc/handle/press ltsc_msgs/srv/PressButton "{button: 1}"``). ``call``
prints the request, then ``response:`` and the response as a YAML document (``ros2 service
call`` prints the response's Python repr there). Bad input is one line on stderr and exit
status 2 before anything is sent; so is a ``--timeout`` that passes without the service or
its reply.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any, TextIO

from ltsc_control.cli.ros_cli_node import add_spin_time_argument, positive_float


def add_service_command(commands: Any) -> None:
    """The ``service`` sub-command and its verbs, on ``ltsc``'s sub-parsers."""
    service = commands.add_parser("service", help="list and call services (ros2 service)")
    verbs = service.add_subparsers(dest="service_command", required=True, metavar="COMMAND")

    lst = verbs.add_parser("list", help="the services in the graph")
    lst.add_argument("-t", "--show-types", action="store_true", help="also show the types")
    lst.add_argument(
        "-c", "--count-services", action="store_true", help="only print the number of services"
    )
    lst.add_argument("--include-hidden-services", action="store_true", help="also hidden services")
    add_spin_time_argument(lst)
    lst.set_defaults(handler=_cmd_list)

    typ = verbs.add_parser("type", help="the type of a service")
    typ.add_argument("service_name", metavar="NAME")
    add_spin_time_argument(typ)
    typ.set_defaults(handler=_cmd_type)

    call = verbs.add_parser("call", help="call a service with a YAML request, print the response")
    call.add_argument("service_name", metavar="NAME", help="e.g. /ltsc/handle/press")
    call.add_argument("service_type", metavar="TYPE", help="e.g. ltsc_msgs/srv/PressButton")
    values = call.add_mutually_exclusive_group()
    values.add_argument(
        "values",
        nargs="?",
        default="{}",
        metavar="YAML",
        help='request fields in YAML, e.g. "{button: 1}" (default: {})',
    )
    values.add_argument("--stdin", action="store_true", help="read the values from stdin")
    call.add_argument(
        "-r", "--rate", type=positive_float, metavar="HZ", help="repeat the call at HZ"
    )
    call.add_argument(
        "--timeout",
        type=positive_float,
        metavar="S",
        help="give up after S seconds waiting for the service or a reply (ltsc only; "
        "default: wait, as ros2)",
    )
    call.set_defaults(handler=_cmd_call)


def _cmd_list(args: argparse.Namespace) -> int:
    from ltsc_control.cli.ros_cli_node import CliNode

    try:
        with CliNode() as cli:
            cli.discover(args.spin_time)
            services = cli.services(include_hidden=args.include_hidden_services)
    except KeyboardInterrupt:
        return 0
    if args.count_services:
        print(len(services))
    else:
        for name, types in services:
            print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _cmd_type(args: argparse.Namespace) -> int:
    from ltsc_control.cli.ros_cli_node import CliNode, similar_names
    from ltsc_control.cli.ros_errors import GraphError

    try:
        with CliNode() as cli:
            name = cli.resolve(args.service_name, "service")
            found: dict[str, list[str]] = {}

            def known() -> bool:
                found.update(cli.services(include_hidden=True))
                return name in found

            if not cli.spin_until(known, args.spin_time):
                similar = similar_names(name, list(found))
                hint = f" (did you mean {', '.join(similar[:3])}?)" if similar else ""
                raise GraphError(f"unknown service {name!r}{hint}")
    except KeyboardInterrupt:
        return 0
    for type_name in found[name]:
        print(type_name)
    return 0


def _cmd_call(args: argparse.Namespace) -> int:
    from ltsc_control.cli.ros_interfaces import service_class
    from ltsc_control.cli.ros_yaml import parse_values, set_message_fields

    srv_type = service_class(args.service_type)
    text = sys.stdin.read() if args.stdin else args.values
    request = srv_type.Request()
    set_message_fields(request, parse_values(text))
    try:
        return call(
            args.service_name,
            srv_type,
            request,
            period=None if args.rate is None else 1.0 / args.rate,
            timeout=args.timeout,
        )
    except KeyboardInterrupt:
        return 0


def call(
    name: str,
    srv_type: Any,
    request: Any,
    *,
    period: float | None = None,
    timeout: float | None = None,
    out: TextIO | None = None,
) -> int:
    """Call ``name`` with ``request`` (every ``period`` s if given, until Ctrl-C) and print
    each response as YAML. ``timeout`` bounds the wait for the service and for each reply."""
    from ltsc_control.cli.ros_cli_node import CliNode
    from ltsc_control.cli.ros_errors import GraphError
    from ltsc_control.cli.ros_yaml import message_to_yaml

    out = out or sys.stdout
    with CliNode() as cli:
        full = cli.resolve(name, "service")
        client = cli.node.create_client(srv_type, full)
        if not client.service_is_ready():
            out.write("waiting for service to become available...\n")
            out.flush()
            if not cli.spin_until(
                client.service_is_ready,
                timeout,
                on_slow=lambda: cli.say_waiting(full, f"service {full}", kind="service"),
            ):
                assert timeout is not None
                raise GraphError(f"service {full} did not become available within {timeout:g} s")
        while True:
            out.write(f"requester: making request: {request!r}\n\n")
            out.flush()
            started = time.monotonic()
            future = client.call_async(request)
            if not cli.spin_until(future.done, timeout):
                client.remove_pending_request(future)
                assert timeout is not None
                raise GraphError(
                    f"no reply from {full} within {timeout:g} s (the server may still have "
                    "carried the request out: check before calling again)"
                )
            response = future.result()
            if response is None:
                raise GraphError(f"the call of {full} failed: {future.exception()!r}")
            out.write("response:\n" + message_to_yaml(response) + "\n")
            out.flush()
            if period is None:
                return 0
            left = period - (time.monotonic() - started)
            if left > 0:
                cli.discover(left)
