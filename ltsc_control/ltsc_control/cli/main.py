"""The ``ltsc`` command: what ``ros2 launch / run / bag`` do, for this project.

    ltsc launch [--only NODES] [--params FILE] [--scenario FILE] [--namespace NS]
                [--input-source SOURCE] [--profile FILE] [--duration S]
    ltsc run <package> <executable> [args…]
    ltsc bag record -o DIR [topics…] [--storage mcap|sqlite3] [--namespace NS] [--duration S]
    ltsc bag play DIR [--rate R] [--loop] [--topics T…] [--namespace NS]
    ltsc bag info DIR
    ltsc demo [--duration S] [--no-gui] [--namespace NS]
    ltsc params dump [NODE…] [--markdown]
    ltsc params defaults [--check]
    ltsc study analyse FILE [--alpha A] [--tlx raw|weighted] [--json OUT] [--plot OUT.png]
    ltsc study template FILE [--weights none|w|pairs] [--force]
    ltsc topic list|info|pub|echo|hz …      (ros2 topic's syntax, see cli/topic.py)
    ltsc service list|type|call …           (ros2 service's syntax, see cli/service.py)
    ltsc study simulate --participants N --seed S --out DIR [--jobs N] [--gradient G]

Sub-commands import what they need when they run, so ``ltsc run`` (which the launcher
uses to start every node) costs no more than the node itself.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from ltsc_control.cli.errors import CliError
from ltsc_control.cli.ros_errors import RosToolError
from ltsc_control.cli.service import add_service_command
from ltsc_control.cli.topic import add_topic_command


def _cmd_run(args: argparse.Namespace) -> int:
    from ltsc_control.cli.run import run_executable

    return run_executable(args.package, args.executable, args.args)


def _cmd_launch(args: argparse.Namespace) -> int:
    from ltsc_control.cli.launch import LaunchConfig, launch

    config = LaunchConfig.from_options(
        only=args.only,
        namespace=args.namespace,
        params_files=args.params or (),
        scenario=args.scenario,
        input_source=args.input_source,
        profile=args.profile,
    )
    return launch(config, duration=args.duration)


def _cmd_bag_record(args: argparse.Namespace) -> int:
    from ltsc_control.cli.bag import RecordOptions, record

    return record(
        RecordOptions(
            output=args.output,
            topics=tuple(args.topics),
            storage=args.storage,
            namespace=args.namespace,
            duration=args.duration,
        )
    )


def _cmd_bag_play(args: argparse.Namespace) -> int:
    from ltsc_control.cli.bag import PlayOptions, play

    return play(
        PlayOptions(
            bag=args.bag,
            rate=args.rate,
            loop=args.loop,
            topics=tuple(args.topics or ()),
            namespace=args.namespace,
            wait_for_subscribers=args.wait_for_subscribers,
            delay=args.delay,
        )
    )


def _cmd_bag_info(args: argparse.Namespace) -> int:
    from ltsc_control.cli.bag import info

    return info(args.bag)


def _cmd_demo(args: argparse.Namespace) -> int:
    from ltsc_control.cli.demo import run_demo

    return run_demo(duration=args.duration, gui=not args.no_gui, namespace=args.namespace)


def _cmd_params_dump(args: argparse.Namespace) -> int:
    from ltsc_control.cli.params_dump import dump, markdown

    if args.markdown:
        sys.stdout.write(markdown())
        return 0
    return dump(args.nodes)


def _cmd_params_defaults(args: argparse.Namespace) -> int:
    from ltsc_control.cli.params_dump import write_defaults

    return write_defaults(check=args.check)


def _cmd_study_analyse(args: argparse.Namespace) -> int:
    from ltsc_control.cli.study import analyse

    return analyse(args.file, alpha=args.alpha, tlx=args.tlx, json_out=args.json, plot=args.plot)


def _cmd_study_template(args: argparse.Namespace) -> int:
    from ltsc_control.cli.study import template

    return template(args.file, weights=args.weights, force=args.force)


def _cmd_study_simulate(args: argparse.Namespace) -> int:
    from ltsc_control.cli.study import simulate

    return simulate(
        participants=args.participants,
        seed=args.seed,
        out_dir=args.out,
        jobs=args.jobs,
        gradient=args.gradient,
        scenario=args.scenario,
        time_limit=args.time_limit,
    )


def _count(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text}")
    return value


def _seed(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def _alpha(text: str) -> float:
    value = float(text)
    if not 0 < value <= 0.5:
        raise argparse.ArgumentTypeError(f"must be in (0, 0.5], got {text}")
    return value


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _non_negative(text: str) -> float:
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ltsc",
        description="Learned task space control: launch the node graph, run nodes, bags, demo, "
        "user study.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    launch = commands.add_parser("launch", help="start the node graph (separate processes)")
    launch.add_argument(
        "--only",
        action="append",
        metavar="NODES",
        help="comma-separated nodes to start (default: all; `ltsc params dump` lists them)",
    )
    launch.add_argument(
        "--params",
        action="append",
        metavar="FILE",
        help="extra parameter YAML (ros2 --params-file format) given to every node after its "
        "defaults; repeatable",
    )
    launch.add_argument("--scenario", metavar="FILE", help="scenario YAML for controller and GUI")
    launch.add_argument("--namespace", default="ltsc", metavar="NS", help="default: ltsc")
    launch.add_argument(
        "--input-source",
        metavar="SOURCE",
        help="the handle simulator's input_source (see `ltsc params dump ftsensor_sim`; "
        "default: topic, the GUI's virtual handle, when the GUI runs and no "
        "--profile/--params is given; else the YAML's)",
    )
    launch.add_argument("--profile", metavar="FILE", help="force profile for the handle simulator")
    launch.add_argument(
        "--duration", type=_positive, metavar="S", help="stop everything after S seconds"
    )
    launch.set_defaults(handler=_cmd_launch)

    run = commands.add_parser("run", help="run one executable of a package, like ros2 run")
    run.add_argument("package")
    run.add_argument("executable")
    run.add_argument("args", nargs=argparse.REMAINDER, help="its arguments (e.g. --ros-args …)")
    run.set_defaults(handler=_cmd_run)

    bag = commands.add_parser("bag", help="record and play rosbag2 bags (rosbags library)")
    bag_commands = bag.add_subparsers(dest="bag_command", required=True, metavar="COMMAND")
    rec = bag_commands.add_parser("record", help="record topics into a new bag")
    rec.add_argument("-o", "--output", required=True, metavar="DIR", help="bag folder (new)")
    rec.add_argument(
        "topics",
        nargs="*",
        help="topics, relative to --namespace (default: handle/wrench joint_states "
        "joint_command ee_pose status)",
    )
    rec.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    rec.add_argument("--namespace", default="ltsc", metavar="NS", help="default: ltsc")
    rec.add_argument("--duration", type=_positive, metavar="S", help="stop after S seconds")
    rec.set_defaults(handler=_cmd_bag_record)

    ply = bag_commands.add_parser("play", help="publish a bag with its recorded timing")
    ply.add_argument("bag", metavar="DIR")
    ply.add_argument("--rate", type=_positive, default=1.0, help="time scale (default 1.0)")
    ply.add_argument("--loop", action="store_true", help="play again and again")
    ply.add_argument(
        "--topics",
        nargs="+",
        metavar="T",
        help="only these topics (relative names resolve against the namespace)",
    )
    ply.add_argument(
        "--namespace",
        metavar="NS",
        help="publish under this namespace instead of the recorded one",
    )
    ply.add_argument(
        "--wait-for-subscribers",
        type=_non_negative,
        default=10.0,
        metavar="S",
        help="wait up to S seconds for every topic to have a subscriber (default 10)",
    )
    ply.add_argument(
        "--delay",
        type=_non_negative,
        default=0.5,
        metavar="S",
        help="then wait S seconds more, for the subscribers to match the player (default 0.5)",
    )
    ply.set_defaults(handler=_cmd_bag_play)

    inf = bag_commands.add_parser("info", help="topics, types, counts and duration of a bag")
    inf.add_argument("bag", metavar="DIR")
    inf.set_defaults(handler=_cmd_bag_info)

    demo = commands.add_parser("demo", help="the paper scenario with a scripted operator")
    demo.add_argument("--duration", type=_positive, metavar="S", help="stop after S seconds")
    demo.add_argument("--no-gui", action="store_true", help="do not start the browser GUI")
    demo.add_argument("--namespace", default="ltsc", metavar="NS", help="default: ltsc")
    demo.set_defaults(handler=_cmd_demo)

    params = commands.add_parser("params", help="parameters of the nodes")
    params_commands = params.add_subparsers(dest="params_command", required=True, metavar="COMMAND")
    pdump = params_commands.add_parser("dump", help="every parameter with default, unit, meaning")
    pdump.add_argument("nodes", nargs="*", help="only these nodes (default: all)")
    pdump.add_argument(
        "--markdown", action="store_true", help="all nodes as Markdown tables (docs/parameters.md)"
    )
    pdump.set_defaults(handler=_cmd_params_dump)
    pdefaults = params_commands.add_parser(
        "defaults",
        help="write every node's defaults YAML (config/<node>.yaml) from the dataclasses",
    )
    pdefaults.add_argument("--check", action="store_true", help="only compare; exit 1 if stale")
    pdefaults.set_defaults(handler=_cmd_params_defaults)

    study = commands.add_parser("study", help="analyse the naive-vs-learned user study")
    study_commands = study.add_subparsers(dest="study_command", required=True, metavar="COMMAND")
    sanalyse = study_commands.add_parser(
        "analyse", help="one-sided Wilcoxon signed-rank tests of a study CSV (docs/study.md)"
    )
    sanalyse.add_argument("file", metavar="FILE", help="study CSV file")
    sanalyse.add_argument(
        "--alpha", type=_alpha, default=0.05, help="significance level (default 0.05)"
    )
    sanalyse.add_argument(
        "--tlx",
        choices=("raw", "weighted"),
        default="raw",
        help="NASA-TLX score: raw mean or weighted by the pairwise comparisons (default raw)",
    )
    sanalyse.add_argument("--json", metavar="OUT", help="also write the results as JSON")
    sanalyse.add_argument(
        "--plot", metavar="OUT.png", help="also draw the paper's Fig. 5 as a PNG (matplotlib)"
    )
    sanalyse.set_defaults(handler=_cmd_study_analyse)
    stemplate = study_commands.add_parser(
        "template", help="write a study CSV with the header and commented-out example rows"
    )
    stemplate.add_argument("file", metavar="FILE")
    stemplate.add_argument(
        "--weights",
        choices=("none", "w", "pairs"),
        default="none",
        help="weighted-TLX columns: none, six w_* weights, or 15 pair_* comparisons",
    )
    stemplate.add_argument("--force", action="store_true", help="overwrite an existing file")
    stemplate.set_defaults(handler=_cmd_study_template)

    add_topic_command(commands)
    add_service_command(commands)
    ssim = study_commands.add_parser(
        "simulate",
        help="the in-silico study: simulated participants do P, N, L offline (docs/study.md)",
    )
    ssim.add_argument("--participants", type=_count, required=True, metavar="N")
    ssim.add_argument("--seed", type=_seed, required=True, metavar="S", help="study seed")
    ssim.add_argument(
        "--out", required=True, metavar="DIR", help="writes study.csv, participants.json"
    )
    ssim.add_argument(
        "--jobs", type=_count, default=1, metavar="N", help="parallel processes (same results)"
    )
    ssim.add_argument(
        "--gradient",
        choices=("normalised", "joint"),
        default="normalised",
        help="the learned law's gradient (controller learned_gradient; default normalised)",
    )
    ssim.add_argument("--scenario", metavar="FILE", help="scenario YAML (default: paper)")
    ssim.add_argument("--time-limit", type=_positive, metavar="S", help="per task (default 180 s)")
    ssim.set_defaults(handler=_cmd_study_simulate)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result: int = args.handler(args)
    except BrokenPipeError:  # output piped into e.g. head: not an error of ours
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - no flush error at exit
        return 0
    except (CliError, RosToolError) as exc:
        subcommand = next(
            (
                getattr(args, verb)
                for verb in ("bag_command", "study_command", "topic_command", "service_command")
                if getattr(args, verb, None)
            ),
            None,
        )
        name = " ".join(part for part in (args.command, subcommand) if part)
        print(f"ltsc {name}: error: {exc}", file=sys.stderr)
        return 2
    return result


if __name__ == "__main__":
    sys.exit(main())
