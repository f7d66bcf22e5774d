"""Geoms that can never collide are found at bind time and warned about once, by entity.

The scene: a ``ghost`` body whose only geom has contype = conaffinity = 0 (switched off), a
``loner`` whose bits match no other geom's (contype 8, conaffinity 8, alone with them), a
``paired`` body with masks off but an explicit ``<pair>`` (it does collide) and a ``mixed``
body with one visual and one colliding geom (fine: visual geoms are normal).
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import pytest

from recospec.errors import BindWarning, RecoWarning
from recospec.gym.mujoco_adapter import MujocoAdapter

mujoco = pytest.importorskip("mujoco")

GOLDEN = Path(__file__).resolve().parents[1] / "golden" / "warnings" / "never-colliding-geom.txt"

XML = """
<mujoco>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="cube" pos="0 0 0.1"><freejoint/><geom name="cube_geom" type="box" size="0.02 0.02 0.02"/></body>
    <body name="ghost" pos="0.3 0 0.1"><freejoint/>
      <geom name="ghost_geom" type="sphere" size="0.02" contype="0" conaffinity="0"/></body>
    <body name="loner" pos="0.6 0 0.1"><freejoint/>
      <geom name="loner_geom" type="sphere" size="0.02" contype="8" conaffinity="8"/></body>
    <body name="paired" pos="0.9 0 0.1"><freejoint/>
      <geom name="paired_geom" type="sphere" size="0.02" contype="0" conaffinity="0"/></body>
    <body name="mixed" pos="-0.3 0 0.1"><freejoint/>
      <geom name="mixed_visual" type="sphere" size="0.03" contype="0" conaffinity="0"/>
      <geom name="mixed_solid" type="sphere" size="0.02"/></body>
  </worldbody>
  <contact><pair geom1="paired_geom" geom2="floor"/></contact>
</mujoco>
"""


@pytest.fixture
def model():
    return mujoco.MjModel.from_xml_string(XML)


def bind_contacts(model, req, *pairs, adapter=None):
    adapter = adapter or MujocoAdapter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        adapter.bind(model, req(contact=pairs))
    return adapter, [w for w in caught if issubclass(w.category, RecoWarning)]


def test_colliding_geoms_reads_masks_and_explicit_pairs(model):
    from recospec.gym.collision_check import colliding_geoms

    can = colliding_geoms(model)
    by_name = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g): bool(can[g])
               for g in range(model.ngeom)}
    assert by_name == {"floor": True, "cube_geom": True, "ghost_geom": False,
                       "loner_geom": False, "paired_geom": True, "mixed_visual": False,
                       "mixed_solid": True}


def test_an_entity_whose_geoms_never_collide_warns_with_the_entity_geom_and_why(model, req):
    _, caught = bind_contacts(model, req, ("cube", "ghost"), ("cube", "loner"))
    assert [w.category for w in caught] == [BindWarning, BindWarning]
    ghost, loner = (str(w.message) for w in caught)
    assert "entity 'ghost'" in ghost and "'ghost_geom'" in ghost and "switched off" in ghost
    assert "entity 'loner'" in loner and "contype 8, conaffinity 8" in loner
    assert "match no geom of another body" in loner


def test_colliding_entities_and_visual_geoms_beside_solid_ones_do_not_warn(model, req):
    _, caught = bind_contacts(model, req, ("cube", "mixed"), ("cube", "paired"))
    assert caught == []


def test_the_warning_is_given_once_per_adapter_and_entity(model, req):
    adapter, first = bind_contacts(model, req, ("cube", "ghost"))
    _, again = bind_contacts(model, req, ("cube", "ghost"), adapter=adapter)
    assert len(first) == 1 and again == []


def test_contacts_of_a_never_colliding_entity_still_read_false(model, req):
    adapter, _ = bind_contacts(model, req, ("cube", "ghost"))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert adapter.state((model, data))["contact"] == {"cube": {"ghost": False}}


def test_a_never_colliding_finger_warns_only_when_grasp_or_touch_is_read(model, req):
    adapter = MujocoAdapter(fingers=("ghost", "cube"), gripper="mixed")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        adapter.bind(model, req(pos=("cube",)))
        assert caught == []
        adapter.bind(model, req(grasp=(("mixed", "loner"),)))
    messages = sorted(str(w.message).split(":")[0] for w in caught)
    assert messages == ["entity 'loner'", "finger 'ghost' of 'mixed'"]


def test_the_warning_text_matches_its_golden_file(model, req):
    _, caught = bind_contacts(model, req, ("cube", "ghost"))
    text = str(caught[0].message) + "\n"
    if os.environ.get("RECOSPEC_UPDATE_GOLDEN"):
        GOLDEN.parent.mkdir(parents=True, exist_ok=True)
        GOLDEN.write_text(text, encoding="utf-8")
    assert text == GOLDEN.read_text(encoding="utf-8")
