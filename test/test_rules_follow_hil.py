"""The `hil` column of test_rules_follow: `tether-deployer hil` flies the mission in four
processes (plant, controller, release logic, reel driver), which a monkeypatch in this process
does not reach. So the rule is changed in its one place in every process instead: a
sitecustomize.py on the children's PYTHONPATH applies test_rules_follow's own change (by its
name in RULES, with pytest.MonkeyPatch) as each interpreter starts (with the test folder and
the checkout on its path: test_rules_follow imports faultlab, which is not installed). Two
rules, one read by the controller (the swing law) and one by the release logic and the plant's
separation interlock (the crossing): each hil mission takes about 30 s."""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

import pytest
from test_rules_follow import PUMPING, RULES

from tether_deployer.hil import run_hil

CHANGE_VARIABLE = "TETHER_DEPLOYER_TEST_RULE_CHANGE"
SITECUSTOMIZE = f'''
import os, sys
_name = os.environ.get("{CHANGE_VARIABLE}")
if _name:
    sys.path[:0] = [{str(Path(__file__).parent)!r}, {str(Path(__file__).parents[1])!r}]
    import pytest
    from test_rules_follow import RULES
    {{r[0]: r[1] for r in RULES}}[_name](pytest.MonkeyPatch())
'''
HIL_RULES = [r for r in RULES if r[0] in ("swing law gain x1.5", "release crossing at 0.01 rad")]


@pytest.fixture(scope="module")
def changed_hil(tmp_path_factory):
    """fly(rule name or None): the hil summary, with that rule changed in every process."""
    hook = tmp_path_factory.mktemp("rule_change")
    (hook / "sitecustomize.py").write_text(SITECUSTOMIZE)
    saved = {k: os.environ.get(k) for k in ("PYTHONPATH", CHANGE_VARIABLE)}

    def fly(name):
        os.environ["PYTHONPATH"] = os.pathsep.join(
            [str(hook)] + ([saved["PYTHONPATH"]] if saved["PYTHONPATH"] else []))
        os.environ.pop(CHANGE_VARIABLE, None)
        if name is not None:
            os.environ[CHANGE_VARIABLE] = name
        try:
            s = run_hil(PUMPING)
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        assert s["status"] == "released", s["status"]
        return SimpleNamespace(hold=s["hold"], release=s["release"])

    return fly


@pytest.fixture(scope="module")
def hil_baseline(changed_hil):
    return changed_hil(None)


@pytest.mark.parametrize("rule, change, cfg, measure, follows", HIL_RULES,
                         ids=[r[0] for r in HIL_RULES])
def test_hil_follows_the_rule(rule, change, cfg, measure, follows, changed_hil, hil_baseline):
    assert cfg is PUMPING
    base, got = measure(hil_baseline), measure(changed_hil(rule))
    assert follows(base, got), f"hil does not follow '{rule}': {base} -> {got}"
