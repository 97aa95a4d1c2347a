"""ros2msg schema text: dependencies concatenated as rosbag2 does, parsable by both decoders."""

from __future__ import annotations

import pytest
from recording_synth import REPO, definitions, encoder, state_dict

from geotruss_recording.errors import RecordingError, SchemaError
from geotruss_recording.schema import (
    SEPARATOR,
    MessageDefinitions,
    field_type_dependencies,
    normalize_type_name,
    schema_names,
)


def test_normalize_type_name() -> None:
    assert normalize_type_name("geotruss_msgs/TrussState") == "geotruss_msgs/msg/TrussState"
    assert normalize_type_name("std_msgs/msg/Header") == "std_msgs/msg/Header"
    for bad in ("TrussState", "a/srv/B", "a/b/c/d", "pkg/9x", ""):
        with pytest.raises(SchemaError):
            normalize_type_name(bad)


def test_field_dependencies_skip_constants_and_primitives() -> None:
    text = (
        'uint8 A = 3\nstring S="x # y"\nstd_msgs/Header header  # c\nfloat64[21] l\n'
        "Local[] items\nstring<=5 s\ngeometry_msgs/msg/Point[9] p\n"
    )
    assert field_type_dependencies(text, "pkg") == [
        ("std_msgs", "Header"),
        ("pkg", "Local"),
        ("geometry_msgs", "Point"),
    ]


def test_step_plan_schema_has_every_dependency_once() -> None:
    text = definitions().schema_text("geotruss_msgs/msg/StepPlan")
    names = list(schema_names(text))
    assert sorted(names) == sorted(
        {
            "std_msgs/msg/Header",
            "builtin_interfaces/msg/Time",
            "geotruss_msgs/msg/TrussConfiguration",
            "geometry_msgs/msg/Point",
            "geotruss_msgs/msg/PhasePlan",
            "geotruss_msgs/msg/PlanStats",
        }
    )
    assert text.count(SEPARATOR + "\nMSG: ") == len(names)
    # top-level definition first, verbatim
    own = (REPO / "geotruss_msgs/msg/StepPlan.msg").read_text().rstrip("\n")
    assert text.startswith(own)


def test_marker_array_schema_from_installed_share() -> None:
    text = MessageDefinitions().schema_text("visualization_msgs/msg/MarkerArray")
    assert "MSG: visualization_msgs/msg/Marker" in text
    assert "MSG: std_msgs/msg/ColorRGBA" in text


def test_missing_definition_is_a_recording_error() -> None:
    with pytest.raises(RecordingError, match="not found under"):
        definitions().schema_text("no_such_pkg/msg/Nothing")


def test_schema_decodes_with_mcap_ros2_and_rosbags() -> None:
    from mcap_ros2._dynamic import generate_dynamic
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    name = "geotruss_msgs/msg/TrussState"
    text = definitions().schema_text(name)
    data = encoder(name)(state_dict(1.25))
    msg = generate_dynamic(name, text)[name](data)
    assert msg.header.stamp.nanosec == 250_000_000 and len(msg.nodes) == 9
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, name))
    msg2 = store.deserialize_cdr(data, name)
    assert list(msg2.lengths) == pytest.approx(list(msg.lengths))
    assert msg2.nodes[3].z == pytest.approx(msg.nodes[3].z)
