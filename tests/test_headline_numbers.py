"""The README's numbers about the main job are what the shipped data says
(``tools/headline_numbers.py`` prints them from ``docs/data`` alone)."""
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tools"))

import headline_numbers  # noqa: E402


def _flat(text):
    return re.sub(r"\s+", " ", text)


def _readme():
    with open(os.path.join(ROOT, "README.md")) as f:
        return f.read()


def _in_short():
    """docs/results.md's "In short": every comparison in a few sentences, moved there from the
    README, which keeps a table of them (``readme_table``)."""
    text = "\n".join(_results_lines())
    start = text.index("## In short")
    return text[start:text.index("\n## ", start + 1)]


def test_every_headline_sentence_is_in_the_readme_word_for_word():
    readme = _flat(_readme())
    lines = headline_numbers.headline_lines()
    assert len(lines) >= 4
    for line in lines[:4]:
        assert _flat(line).strip() in readme, line
    for line in lines[4:]:
        assert _flat(line).strip() in _flat(_in_short()), line


def test_the_readme_table_is_what_the_shipped_facts_print():
    readme = _readme().splitlines()
    assert headline_numbers.readme_table_header() in readme  # DyLam is the lunar preset
    assert "DyLam (`lunar` preset" in headline_numbers.readme_table_header()
    for row in headline_numbers.readme_table():
        assert row in readme, row


def test_the_readme_table_changes_when_a_shipped_number_does(tmp_path, monkeypatch):
    """A report-seed final return moved changes the table (so it is read, not typed)."""
    import json
    import shutil
    group = tmp_path / "lunar_compare"
    shutil.copytree(headline_numbers.COMPARE, group)
    for seed in (1001, 1002, 1003):
        path = group / f"scalar_zoo__{seed}" / "facts.json"
        facts = json.loads(path.read_text())
        facts["final_return"] += 50.0
        path.write_text(json.dumps(facts))
    before = headline_numbers.readme_table()
    monkeypatch.setattr(headline_numbers, "COMPARE", str(group))
    assert headline_numbers.readme_table()[1] != before[1]


def test_the_readme_fits_on_two_screens():
    """The README is the front door: set-up, the main job, the course, the results table and
    where to read more; the rest lives in docs/."""
    assert len(_readme().splitlines()) < 150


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


def test_the_soccer_table_is_in_the_results_in_short():
    """benchmarks/ddpg_soccer.py's three rows (DyLam, Balanced, Move_null) as results.md quotes
    them, from docs/data/soccer's summaries (the steps per second that follow are machine facts)."""
    for line in headline_numbers.soccer_lines():
        assert line in _in_short(), line


def test_the_main_jobs_1m_result_is_in_the_results_in_short():
    """The lunar preset at 1M steps, seeds 1-5: every first step at 200 and their median, from
    docs/data/ppo_lunar_main's facts (exact, from every episode)."""
    assert _flat(headline_numbers.main_1m_line()) in _flat(_in_short())


def _results_lines():
    with open(os.path.join(ROOT, "docs", "results.md")) as f:
        return f.read().splitlines()


def test_every_table_of_results_md_is_what_the_shipped_facts_print():
    """docs/results.md's benchmark printouts and tables, line for line, from docs/data."""
    lines = set(_results_lines())
    flat = _flat("\n".join(_results_lines()))
    for name, block in headline_numbers.results_blocks().items():
        for line in block:
            assert line in lines or _flat(line) in flat, (name, line)


def test_the_results_in_short_are_what_the_shipped_facts_print():
    readme = _flat(_in_short())
    for line in headline_numbers.readme_bullets() + [headline_numbers.soccer_tau_line(),
                                                     headline_numbers.standing_line(),
                                                     headline_numbers.compare_reach_line(),
                                                     headline_numbers.vss_standing_line(),
                                                     headline_numbers.vss3v3_line(),
                                                     headline_numbers.soccer_vss_grid_line(),
                                                     headline_numbers.vss3v3_diagnosis_line(),
                                                     headline_numbers.mo_lunar_standing_line()] \
            + headline_numbers.tuned_ppo_lines():
        assert _flat(line) in readme, line


def test_the_soccer_tables_of_results_md_hold_the_shipped_summaries():
    """Each goal-score and Move cell of the soccer benchmark's per-seed rows and of the grid's
    and the smoothing ablation's tables (the other columns are the machine's: wall time,
    speed, memory, and the episode counts of the run directories)."""
    seeds = headline_numbers.soccer_seed_cells()
    grid = headline_numbers.soccer_grid_cells()
    tau = headline_numbers.soccer_grid_cells(os.path.join(headline_numbers.DATA, "soccer_tau"))
    tau["DyLam_tau0"] = grid["DyLam"]  # the same runs, shipped once (docs/data/README.md)
    seen_seeds, seen_rows = set(), set()
    for line in _results_lines():
        m = re.match(r"^(DyLam|Balanced|Move_null) +(\d) +[\d,]+ +(-?[\d.]+) +(-?[\d.]+) ", line)
        if m:
            assert seeds[m[1], int(m[2])] == (m[3], m[4]), line
            seen_seeds.add((m[1], int(m[2])))
        m = re.match(r"^(\w+) +2/2 +\d+ +([+-][\d.]+ \+- [\d.]+) +([+-][\d.]+ \+- [\d.]+)$", line)
        if m:
            assert (grid if m[1] in grid and m[1] != "DyLam_tau0" else tau)[m[1]] == \
                (m[2], m[3]), line
            seen_rows.add(m[1])
    assert seen_seeds == set(seeds)
    assert set(grid) | set(tau) <= seen_rows


def test_fig7_s_components_are_the_shipped_balanced_runs():
    assert _flat(headline_numbers.fig7_line()) in _flat("\n".join(_results_lines()))


def test_the_kernel_table_is_what_the_shipped_facts_print():
    """docs/reproducibility.md's table of the main job on four machine settings, row for row,
    from docs/data (a changed fact changes a row)."""
    with open(os.path.join(ROOT, "docs", "reproducibility.md")) as f:
        lines = set(f.read().splitlines())
    for row in headline_numbers.kernels_table():
        assert row in lines, row
    with open(os.path.join(ROOT, "README.md")) as f:
        assert _flat(headline_numbers.kernels_line()) in _flat(f.read())
