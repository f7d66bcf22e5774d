"""An entity's position, contacts and angle from separate sources; mappings checked when built."""

from __future__ import annotations

import numpy as np
import pytest

from recospec.errors import BindError, UsageError
from recospec.gym.mujoco_adapter import MujocoAdapter
from recospec.gym.mujoco_sources import Sources, parse_sources

mujoco = pytest.importorskip("mujoco")


def bound(scene, req, entities):
    adapter = MujocoAdapter(entities, fingers=scene.fingers, gripper="hand")
    adapter.bind((scene.model, scene.data), req)
    return adapter


def test_the_single_source_forms_parse_as_before():
    fn = lambda env: (0, 0, 0)
    assert parse_sources("a", "cube") == Sources("cube")
    assert parse_sources("a", ("site", "grip")) == Sources(("site", "grip"))
    assert parse_sources("a", fn) == Sources(fn)


def test_a_mapping_gives_each_channel_its_source():
    got = parse_sources("hand", {"pos": ("site", "grip"), "contact": ["left_pad", ("geom", "x")],
                                 "angle": ("joint", "hand_z")})
    assert got == Sources(("site", "grip"), ("left_pad", ("geom", "x")), ("joint", "hand_z"),
                          split=True)
    assert parse_sources("cube", {"contact": ("geom", "cube_geom")}).pos == "cube"


@pytest.mark.parametrize("source, fragment", [
    ({"contacts": "cube"}, "did you mean 'contact'"),
    ({}, "at least one of"),
    ({"contact": []}, "at least one body, site, joint or geom"),
    ({"contact": lambda env: None}, "a callable gives only positions"),
    ({"angle": ("geom", "lid_geom")}, "geoms have no joint"),
    ({"pos": ("mesh", "cube")}, "kind, name"),
    ({"contact": 3}, "a source or a list of sources"),
    (3.5, "a mapping with keys"),
])
def test_a_bad_mapping_is_a_usage_error_naming_the_entity(source, fragment):
    with pytest.raises(UsageError, match=fragment) as err:
        MujocoAdapter({"thing": source})
    assert "'thing'" in str(err.value)


def test_position_from_a_site_and_contacts_from_one_finger_pad(scene, req):
    entities = {"pad": {"pos": ("site", "grip"), "contact": ("geom", "left_pad")}}
    adapter = bound(scene, req(pos=("pad",), contact=(("pad", "cube"), ("hand", "cube"))), entities)
    s = adapter.state(scene.data)
    np.testing.assert_array_equal(s["pos"]["pad"], scene.data.site_xpos[scene.model.site("grip").id])
    assert s["contact"] == {"pad": {"cube": True}, "hand": {"cube": True}}
    scene.set_joint("left_j", 0.02)  # the left pad leaves the cube; the right one still holds it
    assert adapter.state(scene.data)["contact"] == {"pad": {"cube": False}, "hand": {"cube": True}}


def test_contacts_from_several_sources_are_the_union_of_their_geoms(scene, req):
    entities = {"pads": {"pos": ("site", "grip"), "contact": ["left_pad", ("body", "right_finger")]}}
    adapter = bound(scene, req(contact=(("pads", "cube"),)), entities)
    scene.set_joint("left_j", 0.02)
    assert adapter.state(scene.data)["contact"]["pads"]["cube"] is True
    scene.set_joint("right_j", 0.02)
    assert adapter.state(scene.data)["contact"]["pads"]["cube"] is False


def test_a_callable_position_can_have_contacts_from_a_body(scene, req):
    entities = {"goal": {"pos": lambda env: [1.0, 2.0, 3.0], "contact": "cube"}}
    adapter = bound(scene, req(pos=("goal",), contact=(("hand", "goal"),)), entities)
    s = adapter.state((scene.model, scene.data))
    np.testing.assert_array_equal(s["pos"]["goal"], [1.0, 2.0, 3.0])
    assert s["contact"] == {"hand": {"goal": True}}


def test_the_angle_from_its_own_joint(scene, req):
    entities = {"lid_handle": {"pos": ("geom", "lid_geom"), "angle": ("joint", "lid_hinge")}}
    adapter = bound(scene, req(pos=("lid_handle",), angle=("lid_handle",)), entities)
    scene.set_joint("lid_hinge", 0.3)
    s = adapter.state(scene.data)
    assert s["angle"]["lid_handle"] == pytest.approx(0.3)
    np.testing.assert_array_equal(s["pos"]["lid_handle"],
                                  scene.data.geom_xpos[scene.model.geom("lid_geom").id])


def test_only_the_sources_of_the_channels_read_are_looked_up(scene, req):
    entities = {"cube": {"pos": ("body", "no_such_body"), "contact": ("geom", "cube_geom")}}
    adapter = bound(scene, req(contact=(("hand", "cube"),)), entities)
    assert adapter.state(scene.data)["contact"] == {"hand": {"cube": True}}
    with pytest.raises(BindError, match="for its position source.*fix its 'pos' source"):
        bound(scene, req(pos=("cube",)), entities)


def test_a_misnamed_contact_source_names_the_channel_and_the_closest_names(scene, req):
    entities = {"pad": {"pos": ("site", "grip"), "contact": ["left_pad", ("geom", "rigth_pad")]}}
    with pytest.raises(BindError) as err:
        bound(scene, req(contact=(("pad", "cube"),)), entities)
    message = str(err.value)
    assert "entity 'pad'" in message and "for its contact source" in message
    assert "right_pad" in message.split("closest names in the model:")[1]


def test_a_callable_position_without_a_contact_source_still_refuses_contacts(scene, req):
    with pytest.raises(BindError, match="callable.*'contact'"):
        bound(scene, req(contact=(("goal", "cube"),)), {"goal": {"pos": lambda env: (0, 0, 0)}})
