"""Parameter schemas of the infra test nodes (ROS-free: the launcher imports this file)."""

from geotruss_core.param_schema import Param, Schema

TALKER = Schema(
    "talker",
    {
        "topic": Param(str, "truss_state", description="topic to publish TrussState on"),
        "rate_hz": Param(float, 20.0, min=1.0, max=200.0, unit="Hz", description="publish rate"),
        "nonce": Param(
            str,
            "",
            description="written to header.frame_id, so listeners can tell "
            "this talker from any other",
        ),
        "die_after_s": Param(
            float,
            0.0,
            min=0.0,
            max=60.0,
            unit="s",
            description="crash (os._exit) after this long; 0: never",
        ),
        "exit_code": Param(int, 3, min=0, max=255, description="exit code of the crash"),
        "spawn_child": Param(bool, False, description="start a `sleep` child in the process group"),
        "stubborn": Param(bool, False, description="ignore SIGINT and SIGTERM (needs SIGKILL)"),
    },
)

LISTENER = Schema(
    "listener",
    {
        "topic": Param(str, "truss_state", description="topic to subscribe to"),
        "nonce": Param(str, "", description="accept only messages whose frame_id equals this"),
        "count": Param(
            int,
            0,
            min=0,
            max=100000,
            description="exit 0 after this many valid messages; 0: run until stopped",
        ),
        "timeout_s": Param(
            float,
            0.0,
            min=0.0,
            max=120.0,
            unit="s",
            description="exit 1 when `count` messages did not arrive in time; 0: none",
        ),
    },
)
