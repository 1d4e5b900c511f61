"""The study's cases as data: the order they are given to the workers."""

from cosim import mte
from cosim.cases import longest_first


def test_the_longest_manoeuvre_starts_first_and_every_case_runs_once():
    cases = [(n, lv) for n in ("quick-hop", "side-step", "hover-turn", "slalom") for lv in (1, 2, 3)]
    order = longest_first(cases)
    assert sorted(order) == sorted(cases)
    durations = [mte.path(*c).duration_s for c in order]
    assert durations == sorted(durations, reverse=True)
    assert order[0] == ("slalom", 3) and order[-1] == ("hover-turn", 1)


def test_a_case_whose_manoeuvre_cannot_be_made_keeps_its_place_at_the_end():
    # an unknown manoeuvre fails in its own case, with its own error, not in the ordering
    order = longest_first([("no-such-mte", 1), ("hover-turn", 1), ("slalom", 1)])
    assert order == [("slalom", 1), ("hover-turn", 1), ("no-such-mte", 1)]
