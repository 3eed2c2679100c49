from __future__ import annotations

import pytest

from teriyaki.pddl import PlanError
from teriyaki.pddl.plan import Step, format_plan, parse_plan


def test_reads_every_dialect() -> None:
    text = """; a comment line
0.00100: (release-links link3 link2 joint2 gleft gright) [0.001]
(LINK-TO-CENTRAL-GRASP LINK2 LINK1 JOINT3 JOINT1 GLEFT GRIGHT)
   2: ( take-links-to-move link1 link2 joint1 gleft gright )  ; trailing comment

"""
    steps = parse_plan(text)
    assert [s.name for s in steps] == ["release-links", "link-to-central-grasp", "take-links-to-move"]
    assert steps[1].args == ("link2", "link1", "joint3", "joint1", "gleft", "gright")
    assert [s.line for s in steps] == [2, 3, 4]


def test_round_trip_ipc_and_plain() -> None:
    steps = [Step("a", ("x", "y")), Step("b", ())]
    ipc = format_plan(steps)
    assert ipc == "0.00100: (a x y)\n1.00100: (b)\n"
    assert [(s.name, s.args) for s in parse_plan(ipc)] == [(s.name, s.args) for s in steps]
    assert format_plan(steps, timestamps=False) == "(a x y)\n(b)\n"


@pytest.mark.parametrize("line", ["0.00100: (release-links link3 lin", "release-links x", "()", "(a (b))"])
def test_bad_lines_name_the_line(line: str) -> None:
    with pytest.raises(PlanError) as e:
        parse_plan("(ok)\n" + line, "p.plan")
    assert str(e.value).startswith("p.plan:2:")
