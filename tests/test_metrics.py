"""The summary rows of tdbn.measures.metrics on tables whose answers are known."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tdbn.measures.metrics import every_phase_rows


def phase_table(closest: np.ndarray, running: np.ndarray) -> pd.DataFrame:
    return pd.DataFrame({"run": np.arange(len(closest)), "closest_to_deepest": closest,
                         "run_last_second_fraction": running})


@pytest.mark.parametrize("reaching, ok", [(44, True), (43, False)])  # 90% of 48 is 43.2
def test_bend_from_every_phase_needs_nine_in_ten_runs_to_reach(reaching, ok):
    closest = np.where(np.arange(48) < reaching, 0.45, 0.9)
    rows = {row["metric"]: row for row in every_phase_rows(phase_table(closest, np.ones(48)))}
    assert rows["bend_from_every_phase_reached"]["value"] == reaching
    assert rows["bend_from_every_phase_reached"]["ok"] is ok
    assert rows["bend_from_every_phase_closest_max"]["value"] == pytest.approx(0.9)
    assert rows["bend_from_every_phase_end_running"]["ok"] is True


def test_bend_from_every_phase_every_run_must_end_running():
    running = np.ones(48)
    running[5] = 0.8  # one run still bending or walking in its last second
    rows = {row["metric"]: row for row in every_phase_rows(phase_table(np.full(48, 0.3), running))}
    assert rows["bend_from_every_phase_end_running"]["value"] == 47
    assert rows["bend_from_every_phase_end_running"]["ok"] is False
