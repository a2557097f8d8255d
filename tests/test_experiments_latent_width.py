"""experiments.latent_width: P control of a trained run with the latent width from the simulator's
states and from the validation frames, on the same pairs, measured once per run."""

from experiments import latent_width


def test_both_width_sources_are_measured_on_the_runs_own_pairs(tiny_run, tmp_path, capsys):
    out = tmp_path / "widths"
    results = latent_width.main(["--runs", str(tiny_run), "--out", str(out)])
    (name, entry), = results["runs"].items()
    assert set(entry["width_from"]) == {"states", "frames"} and len(entry["width_ratio"]) == 2
    assert entry["episodes"] == 2 and entry["seed"] == 0  # the tiny run's own evaluation
    assert all(0 <= entry["width_from"][s]["success_rate"] <= 1 for s in ("states", "frames"))
    assert f"| {name} | development | " in (out / "results.md").read_text()
    latent_width.main(["--runs", str(tiny_run), "--out", str(out)])
    assert f"{name}: done, skipped" in capsys.readouterr().out
