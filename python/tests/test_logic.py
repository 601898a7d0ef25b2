"""navrl.logic against the 256 reference cases (Lydia, flloat, LTLf2DFA and corner cases)."""

from __future__ import annotations

import json
import pathlib

import pytest

import navrl
from navrl import logic

HERE = pathlib.Path(__file__).resolve()
CANDIDATES = [
    HERE.parents[2] / "crates" / "navrl-logic" / "tests" / "data" / "cases.jsonl",
    HERE.parents[3] / "shared" / "reference" / "ltlf" / "cases.jsonl",
]


def load_cases() -> list[dict]:
    for path in CANDIDATES:
        if path.is_file():
            return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    raise FileNotFoundError(f"reference cases not found at {CANDIDATES}")


CASES = load_cases()


def test_there_are_256_cases():
    assert len(CASES) == 256


def traces(case):
    for field, want in (("traces_accept", True), ("traces_reject", False)):
        for t in case[field]:
            yield [set(step) for step in t], want


@pytest.mark.parametrize("case", CASES, ids=[c["id"] for c in CASES])
def test_reference_case(case):
    lydia = case["formula_by_tool"]["lydia"]
    # Lydia syntax and semantics: traces, the empty trace, the minimal size.
    dfa = logic.compile(lydia, logic=case["logic"])
    for trace, want in traces(case):
        assert dfa.accepts(trace) == want, (lydia, trace)
        assert logic.check(lydia, trace, logic=case["logic"]) == want
    empty = case["empty_trace_accepted"].get("lydia")
    if empty is not None:
        assert dfa.accepts([]) == empty
    want_states = case["min_dfa_states_by_tool"].get("lydia") or case["min_dfa_states"]
    assert dfa.num_states == want_states
    # Non-empty semantics: size and traces, the empty trace rejected.
    ne = logic.compile(lydia, logic=case["logic"], semantics="nonempty")
    assert ne.num_states == case["min_dfa_states_nonempty_semantics"]
    assert not ne.accepts([])
    for trace, want in traces(case):
        assert ne.accepts(trace) == want
    # The formula as its source wrote it, in its own dialect.
    dialect = "lydia" if case["input_dialect"] == "lydia" else "ltlf2dfa"
    src = logic.compile(case["formula"], logic=case["logic"], dialect=dialect)
    for trace, want in traces(case):
        assert src.accepts(trace) == want, (case["formula"], trace)


def test_dfa_api():
    dfa = logic.compile("<!red*; red; !blue*; blue>end", alphabet="at_most_one")
    assert dfa.propositions == ["blue", "red"]
    q0 = dfa.initial
    assert dfa.distance(q0) == 2
    q1 = dfa.step(q0, {"red"})
    assert dfa.distance(q1) == 1
    q2 = dfa.step(q1, frozenset({"blue"}))
    assert q2 in dfa.accepting and dfa.distance(q2) == 0
    assert isinstance(dfa.accepting, frozenset)
    assert dfa.accepts([{"red"}, set(), {"blue"}])
    assert not dfa.accepts([{"blue"}, {"red"}])
    assert json.loads(dfa.to_json())["states"] == dfa.num_states
    assert dfa.to_dot().startswith("digraph")
    assert dfa.to_hoa().startswith("HOA: v1")
    assert all(0 <= t < dfa.num_states for _, t in dfa.transitions(q0))
    with pytest.raises(navrl.InputError, match="unknown atom"):
        dfa.step(q0, {"green"})
    with pytest.raises(ValueError, match="not a state"):
        dfa.step(dfa.num_states, set())
    with pytest.raises(ValueError, match="set of proposition names"):
        dfa.step(q0, "red")


def test_logic_is_guessed_like_the_cli():
    assert logic.compile("<a>tt").num_states == logic.compile("<a>tt", logic="ldlf").num_states
    assert logic.check("G(a -> F b)", [{"a"}, {"b"}])
    assert not logic.check("G(a -> F b)", [{"b"}, {"a"}])


def test_formula_error_has_column_and_caret():
    with pytest.raises(navrl.FormulaError) as err:
        logic.compile("F(a & )")
    assert isinstance(err.value, ValueError)
    assert err.value.column == 7
    text = str(err.value)
    assert "column 7" in text and "^" in text
    # The caret sits under the fault, as the CLI prints it.
    lines = text.splitlines()
    assert lines[2].index("^") == lines[1].index(")")


def test_state_budget_error_is_clear_and_fast():
    formula = " & ".join(f"F(p{i})" for i in range(12))  # 4096 states
    with pytest.raises(navrl.StateBudgetError, match="budget of 100"):
        logic.compile(formula, max_states=100)
    assert logic.compile(formula).num_states == 4096


def test_bad_options_name_the_option():
    with pytest.raises(navrl.InputError, match="dialect"):
        logic.compile("a", dialect="spot")
    with pytest.raises(navrl.InputError, match="semantics"):
        logic.compile("a", semantics="empty")
    with pytest.raises(navrl.InputError, match="logic"):
        logic.compile("a", logic="ctl")
    with pytest.raises(navrl.InputError, match="alphabet"):
        logic.compile("a", alphabet="some")


def test_explicit_alphabet():
    dfa = logic.compile("F(a & b)", alphabet=[{"a"}, {"b"}, set()])
    # a and b never hold together: the formula is unsatisfiable on this alphabet.
    assert all(dfa.distance(q) is None for q in range(dfa.num_states))
