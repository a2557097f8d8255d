"""data_gen.workers: the rendering workers record the same bytes as one process, a worker's
error fails the run, and the workers do not run the parent's main script again."""

import json
import os

import pytest
from conftest import assert_same_data, run_python
from tqdm import tqdm

from data_gen import make_env  # sets MUJOCO_GL before mujoco is imported
from data_gen.recording import generate_dataset
from data_gen.workers import start_worker_server


def test_forked_workers_record_the_same_bytes(tmp_path):
    args = dict(env="pointmass", episodes=400, steps=5, seed=2, image_size=16, chunk_episodes=4,
                progress=False)
    start_worker_server(wait=True)  # so that the worker starts at once and takes its share
    out = tmp_path / "parallel"
    partial = generate_dataset(**args, out=out, workers=2, shard=(0, 2))
    recorders = {json.loads(info.read_text())["pid"] for info in partial.glob("chunks/*/chunk.json")}
    assert os.getpid() in recorders and len(recorders) == 2  # this process and one worker
    assert generate_dataset(**args, out=out, workers=2, shard=(1, 2)) == out
    assert_same_data(out, generate_dataset(**args, out=tmp_path / "serial", workers=1))


def test_a_failing_worker_fails_the_run_with_its_error(tmp_path):
    """This process records with a working environment; the worker's cannot be made."""
    from data_gen.recording import _record_chunks

    start_worker_server(wait=True)
    plan = {"env": "nowhere", "episodes": 400, "steps": 3, "seed": 7, "image_size": 16,
            "actions": "random_walk", "chunk_episodes": 2}
    with pytest.raises(RuntimeError, match="a rendering worker failed: .*unknown env 'nowhere'"):
        _record_chunks(list(range(200)), plan, tmp_path, make_env("pointmass", image_size=16),
                       workers=2, bar=tqdm(disable=True))


WORKER_SCRIPT = """
import json, os, sys
from pathlib import Path
with open(sys.argv[1], "a") as marker:  # one line each time this script is executed
    marker.write(__name__ + "\\n")
if __name__ == "__main__":
    from data_gen.recording import generate_dataset
    from data_gen.workers import start_worker_server
    start_worker_server(wait=True)
    partial = generate_dataset("pointmass", episodes=400, steps=5, seed=2, out=Path(sys.argv[2]),
                               workers=2, image_size=16, chunk_episodes=4, progress=False, shard=(0, 2))
    print(len({json.loads(info.read_text())["pid"] for info in partial.glob("chunks/*/chunk.json")}))
"""


def test_workers_do_not_run_the_main_script_again(tmp_path):
    """multiprocessing would re-import the parent's main script in every worker (under
    ``python train.py``: Lightning and the models, seconds per worker)."""
    script, marker = tmp_path / "main_script.py", tmp_path / "imports.txt"
    script.write_text(WORKER_SCRIPT)
    result = run_python(str(script), str(marker), str(tmp_path / "data"), timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split()[-1] == "2"  # a worker recorded chunks too
    assert marker.read_text().split() == ["__main__"]  # ... without running this script
