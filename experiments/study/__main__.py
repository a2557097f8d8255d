"""``python -m experiments.study``: the study's command (:func:`experiments.study.cli.main`)."""

from experiments.study.cli import main

main()
