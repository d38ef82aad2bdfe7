"""rrcsim's introspection of a running graph through the standard ROS 2 services: `param`
(list, get, describe or set a node's parameters) and `lifecycle` (a controller's state and
transitions). Both parse their own options (ros_introspect); PARSERS lists them in `rrcsim
--help`, SELF_PARSING runs them."""

from __future__ import annotations

from .cli_options import add_self_parsing_command


def add_param_parser(sub) -> None:
    add_self_parsing_command(
        sub,
        "param",
        help="list, get, describe or set a running node's parameters (standard parameter "
        "services); "
        "see rrcsim param -h",
    )


def run_param(argv: list[str]) -> int:
    """`rrcsim param ...`: the standard parameter services."""
    from .ros_introspect import main as introspect_main

    return introspect_main("param", argv)


def add_lifecycle_parser(sub) -> None:
    add_self_parsing_command(
        sub,
        "lifecycle",
        help="a controller's lifecycle state and transitions (standard lifecycle services); "
        "see rrcsim lifecycle -h",
    )


def run_lifecycle(argv: list[str]) -> int:
    """`rrcsim lifecycle ...`: the standard lifecycle services."""
    from .ros_introspect import main as introspect_main

    return introspect_main("lifecycle", argv)


PARSERS = {"param": add_param_parser, "lifecycle": add_lifecycle_parser}
SELF_PARSING = {"param": run_param, "lifecycle": run_lifecycle}
