"""benchmarks.machine: the steal meter, the rate with the stolen time given back, and where results are written."""

import json
import os
from pathlib import Path

import pytest
import torch

from benchmarks import machine
from benchmarks.machine import StealMeter, Timing, write_results


def test_steal_meter_reads_a_share_of_cpu_time(monkeypatch):
    """Over a block during which /proc/stat counted 1000 CPU jiffies, 50 of them stolen, the share
    is 5% and the stolen time 50 jiffies in seconds; where /proc/stat is unreadable, both are None."""
    readings = iter([(100, 10_000), (150, 11_000)])  # (steal, total) jiffies before and after
    monkeypatch.setattr(machine, "cpu_jiffies", lambda: next(readings))
    with StealMeter() as steal:
        pass
    assert steal.share == 0.05 and steal.stolen == pytest.approx(50 / os.sysconf("SC_CLK_TCK"))
    monkeypatch.setattr(machine, "cpu_jiffies", lambda: None)
    with StealMeter() as unreadable:
        pass
    assert unreadable.share is None and unreadable.stolen is None


@pytest.mark.parametrize("amx, avx512_bf16, named", [(True, True, "AMX"), (False, True, "AVX-512 BF16"),
                                                     (False, False, "no bf16 arithmetic")])
def test_the_machine_line_names_the_cpus_bf16_arithmetic(monkeypatch, amx, avx512_bf16, named):
    """Two CPUs of one model name (AMD EPYC with and without AVX-512 BF16) train at different
    speeds, so the line every table quotes says which bf16 units the CPU has."""
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: amx, raising=False)
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: avx512_bf16, raising=False)
    cpu = machine.machine().split("(", 1)[1].split(")", 1)[0]
    assert cpu.endswith(f", {named}")


def test_rate_without_steal_gives_back_each_process_its_share():
    timing = Timing(count=100, seconds=10.0, processes=2, stolen=4.0)  # 2 s stolen from each
    assert timing.rate == 10.0 and timing.rate_without_steal == pytest.approx(100 / 8)
    assert Timing(100, 10.0).rate_without_steal is None


def test_results_go_to_the_resolved_out_and_their_paths_are_printed(tmp_path, monkeypatch, capsys):
    """A relative OUT is taken from the working directory: NAME.json holds the summary, NAME.md
    the table, and the printed lines are the table and the two absolute paths."""
    monkeypatch.chdir(tmp_path)
    path = write_results(Path("results") / "bench", "part", {"rate": 2.5}, ["| part | 2.5 |"])
    out = tmp_path.resolve() / "results" / "bench"
    assert path == out / "part.json" and json.loads(path.read_text()) == {"rate": 2.5}
    assert (out / "part.md").read_text() == "| part | 2.5 |\n"
    printed = capsys.readouterr().out.splitlines()
    assert printed == ["| part | 2.5 |", f"wrote {out / 'part.json'} and {out / 'part.md'}"]
