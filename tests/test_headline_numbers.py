"""The README's numbers about the main job are what the shipped data says
(``benchmarks/headline_numbers.py`` prints them from ``docs/data`` alone)."""
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "benchmarks"))

import headline_numbers  # noqa: E402


def _flat(text):
    return re.sub(r"\s+", " ", text)


def test_every_headline_sentence_is_in_the_readme_word_for_word():
    with open(os.path.join(ROOT, "README.md")) as f:
        readme = _flat(f.read())
    lines = headline_numbers.headline_lines()
    assert len(lines) >= 4
    for line in lines:
        assert _flat(line).strip() in readme, line


def test_the_headline_numbers_come_from_the_files(tmp_path):
    """A shipped number changed by one in its last printed digit changes the sentence."""
    import json
    import shutil
    group = tmp_path / "group"
    shutil.copytree(headline_numbers.GROUP, group)
    path = group / "dylam__1" / "facts.json"
    facts = json.loads(path.read_text())
    facts["final_return"] += 0.1
    path.write_text(json.dumps(facts))
    assert headline_numbers.headline_lines(str(group)) != headline_numbers.headline_lines()


def test_the_soccer_table_is_in_the_readme():
    """benchmarks/ddpg_soccer.py's three rows (DyLam, Balanced, Move_null) as the README quotes
    them, from docs/data/soccer's summaries (the steps per second that follow are machine facts)."""
    with open(os.path.join(ROOT, "README.md")) as f:
        readme = f.read()
    for line in headline_numbers.soccer_lines():
        assert line in readme, line


def test_the_main_jobs_1m_result_is_in_the_readme():
    """The lunar preset at 1M steps, seeds 1-5: every first step at 200 and their median, from
    docs/data/ppo_lunar_main's facts (exact, from every episode)."""
    with open(os.path.join(ROOT, "README.md")) as f:
        readme = _flat(f.read())
    assert _flat(headline_numbers.main_1m_line()) in readme
