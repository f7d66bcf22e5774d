"""Missing imports: the library to add is the smallest one that declares the names used."""

from __future__ import annotations

from recospec.lang.loader import load

TASK = """
task push {
  instruction "Push the block onto the spot."
  components dist, %s
  entity gripper: gripper
  entity block: object
  entity spot: %s
  stage push
}
"""


def only_error(tmp_path, components: str, kind: str):
    path = tmp_path / "push.reco"
    path.write_text(TASK % (components, kind), encoding="utf-8")
    errors = [d for d in load(path).diagnostics if d.level == "error"]
    assert len(errors) == 1, [d.render() for d in errors]
    return errors[0]


def test_a_spec_using_only_stdlib_names_is_told_to_import_the_stdlib(tmp_path):
    """planar.reco imports stdlib.reco, so it declares every stdlib name too: the tie goes to
    the library that declares fewer names."""
    diag = only_error(tmp_path, "place", "receptacle { radius = 0.1 height = 0.1 }")
    assert diag.hint.startswith('add import "stdlib.reco"')


def test_a_spec_using_planar_names_is_told_to_import_planar(tmp_path):
    diag = only_error(tmp_path, "place_xy", "point_goal")
    assert diag.hint.startswith('add import "planar.reco"')
