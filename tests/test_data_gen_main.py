"""`python -m data_gen` (data_gen/__main__.py): it records a dataset, and bad arguments are one-line errors."""

from conftest import run_python, start_python

from data_gen.dataset import load_dataset


def test_cli(tmp_path):
    """The command records the dataset asked for and reports its speed; an unknown environment lists
    the valid ones, zero episodes is refused."""
    out = tmp_path / "cli"
    done = run_python("-m", "data_gen", "--env", "pointmass", "--episodes", "2", "--steps", "3", "--seed", "1",
                      "--out", str(out), "--workers", "1")
    assert done.returncode == 0, done.stderr
    assert str(out) in done.stdout and "frames/s" in done.stdout
    assert load_dataset(out)[1]["episodes"] == 2

    bad = run_python("-m", "data_gen", "--env", "nope", "--episodes", "2", "--steps", "3", "--out", str(tmp_path / "x"))
    assert bad.returncode != 0 and "pointmass" in bad.stderr
    bad = run_python("-m", "data_gen", "--env", "pointmass", "--episodes", "0", "--steps", "3",
                     "--out", str(tmp_path / "y"))
    assert bad.returncode != 0 and "episodes" in bad.stderr


def test_cli_errors_are_one_line(tmp_path):
    for bad, message in ((["--shard", "2/2"], "--shard: must be i/n"),
                         (["--episodes", "-1"], "--episodes must be positive")):
        args = ["--env", "pointmass", "--episodes", "2", "--steps", "3", "--out", str(tmp_path / "x")]
        run = start_python("-m", "data_gen", *args, *bad)
        _, stderr = run.communicate(timeout=60)
        assert run.returncode == 2 and message in stderr and len(stderr.strip().splitlines()) == 1
