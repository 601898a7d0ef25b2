"""LTLf / LDLf formulas to minimal DFAs (navrl-logic), with the options of ``navrl dfa``.

>>> from navrl import logic
>>> dfa = logic.compile("<!red*; red; !blue*; blue>end")
>>> q = dfa.step(dfa.initial, {"red"})
>>> dfa.accepts([{"red"}, set(), {"blue"}])
True
>>> logic.check("F(a & X[!] b)", [{"a"}, {"b"}])
True

``compile(formula, logic=None, dialect="lydia", semantics="lydia", alphabet="all",
max_states=200000)``:

- ``logic``: ``"ltlf"`` or ``"ldlf"``; ``None`` guesses as ``navrl dfa`` does (LDLf when the
  formula uses ``<...>`` or ``[...]``).
- ``dialect``: ``"lydia"`` (Lydia/pylogics: ``X[!]`` strong next, ``X`` weak) or
  ``"ltlf2dfa"`` (LTLf2DFA/flloat: ``X`` strong, ``WX`` weak).
- ``semantics``: ``"lydia"`` (Lydia's answers, the empty trace included) or ``"nonempty"``
  (flloat: traces have at least one step).
- ``alphabet``: ``"all"``, ``"at_most_one"`` (at most one proposition true per step), or a
  list of the letters that can occur (each a set of names).
- ``max_states``: the construction's state budget; passing it raises
  ``navrl.StateBudgetError``.

A malformed formula raises ``navrl.FormulaError`` (a ``ValueError``) with ``.column`` and
the CLI's caret message.
"""

from ._navrl import Dfa, check, compile

__all__ = ["Dfa", "check", "compile"]
