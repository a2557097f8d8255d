"""What the study runs: the variants of each environment, read from ``configs/study/variants.yaml`` (the claims'
and the comparisons' named ones), the key of a run in results.json, the runs that a command plans, in the order
that fills the tables row by row, and where a run's study evaluations and figures are kept."""

from pathlib import Path

from eval.protocol import SPLITS, split
from eval.variants import VARIANTS_FILE, Variant, checked_block, read_variants_file
from nvae.errors import UserError


def read_variants(path: Path) -> tuple[dict[str, dict[str, list[str]]], dict[str, dict[str, dict[str, Variant]]]]:
    """The variants of ``path`` (``configs/study/variants.yaml``): its ``claims`` block, and each
    comparison's environments with the ``named`` block that each one names, in the file's order.

    Returns:
        ``(claims, comparisons)``: ``{env: {variant: arguments}}`` and
        ``{comparison: {env: {variant: arguments, or the claim variant whose runs it shares}}}``.

    Raises:
        ValueError: an argument that is not a string (an unquoted number or boolean), a claim
            variant that shares another's runs, or a comparison that names no block of ``named``.
    """
    config = read_variants_file(path)
    claims = {env: checked_block(block, f"claims: {env}:", path) for env, block in config["claims"].items()}
    named = {name: checked_block(block, f"named: {name}:", path, shared=True)
             for name, block in config["named"].items()}
    unknown = [block for envs in config["comparisons"].values() for block in envs.values() if block not in named]
    if unknown:
        raise ValueError(f"{path}: comparisons name the unknown block {unknown[0]!r}; known: {', '.join(named)}")
    comparisons = {comparison: {env: named[block] for env, block in envs.items()}
                   for comparison, envs in config["comparisons"].items()}
    return claims, comparisons


# VARIANTS: the claim variants of each environment, in the study's order: extra `train.py fit` arguments where a
# claim compares settings, applied after configs/envs/ENV.yaml and before the command's TRAIN_ARGS.
# COMPARISON_VARIANTS: the named variants of each comparison (experiments.study.verdicts.COMPARISONS: the paper's
# baselines, richer posteriors, remedies), which run only when --variants names them.
VARIANTS, COMPARISON_VARIANTS = read_variants(VARIANTS_FILE)
BASE_AXIS = {"panda_base3": "joint1"}  # environments whose claim is scored per bin of the base angle
BASE_BIN_COUNT = 5  # bins of the base angle (the verdict rules' BASE_BINS gives the reason)
MATCHED = ["--eval_axes", "matched"]  # P control on the latent axes matched to the actions (eval.control)
OBSERVED_SEED = 0  # the seed whose checkpoint eval.observability evaluates, where a comparison asks for it

PI_EVAL = "control_pi"  # the PI evaluation's folder under the run's eval/
P_ACTIONS_EVAL = "control_p_actions"  # that of P on the axes matched to the actions (evaluate_p_on_action_axes)
PI_FIGURES = [(f"{PI_EVAL}/trajectories.png", "pi_trajectories.png")]


def keeps_every_figure(seed: int) -> bool:
    """Whether a run of ``seed`` keeps every figure in ``OUT/figures`` (its reconstructions and its
    P and PI trajectories beside its latent map): the first seed of each split of the held-out
    protocol does, and shows what the other seeds' numbers mean; the others keep their latent map
    (results/README.md: what is committed)."""
    return seed in {split(name).seeds[0] for name in SPLITS}
OBSERVABILITY_FIGURE = ("observability/observability.png", "observability.png")


def named_variants() -> dict[str, dict[str, Variant]]:
    """The named variants of every environment (:data:`COMPARISON_VARIANTS`), in table order:
    those of every comparison the environment is in, in the comparisons' order.

    Raises:
        ValueError: two comparisons give one name of an environment different arguments.
    """
    named: dict[str, dict[str, Variant]] = {}
    for variants_of_env in COMPARISON_VARIANTS.values():
        for env, variants in variants_of_env.items():
            for name, arguments in variants.items():
                if named.setdefault(env, {}).setdefault(name, arguments) != arguments:
                    raise ValueError(f"{env}: the variant {name!r} has two meanings")
    return named


def shared_variant(env: str, variant: str) -> str:
    """The variant whose runs ``variant`` of ``env`` is: the claim variant that a named variant
    shares, else ``variant`` itself."""
    named = named_variants().get(env, {}).get(variant)
    return named if isinstance(named, str) else variant


def variant_args(env: str, variant: str) -> list[str]:
    """The ``train.py fit`` arguments of a run's variant, a claim variant or a named one."""
    return VARIANTS[env][variant] if variant in VARIANTS[env] else named_variants()[env][variant]


def full_transition(arguments: list[str]) -> bool:
    """Whether ``train.py`` arguments train the NVAE with full A, B, C (``--model.transition full``)."""
    return any(a == "--model.transition" and b == "full" for a, b in zip(arguments, arguments[1:]))


def run_key(env: str, variant: str, seed: int) -> str:
    """The key of a run in results.json: ``ENV/VARIANT/seedS``."""
    return f"{env}/{variant}/seed{seed}"


def planned_runs(envs: list[str], variants: list[str] | None, seeds: list[int]) -> list[tuple[str, str, int]]:
    """The ``(env, variant, seed)`` runs to make, in the order that fills the tables row by row:
    environments in the study's order, then each one's variants (the claims' in :data:`VARIANTS`
    order, then the named ones of :data:`COMPARISON_VARIANTS`), then seeds. A named variant that
    shares a claim variant's runs plans those (once, in the claim variant's place).

    Arguments:
        envs: environment names, keys of :data:`VARIANTS`.
        variants: variant names to run (None: every claim variant, and no named one); an
            environment none of whose variants is named is left out.
        seeds: the seeds.

    Raises:
        UserError: an unknown environment, or a variant that none of ``envs`` has.
    """
    unknown = [e for e in envs if e not in VARIANTS]
    if unknown:
        raise UserError(f"unknown environment {unknown[0]!r}; valid: {', '.join(VARIANTS)}")
    named = named_variants()
    names = list(dict.fromkeys(v for e in envs for v in [*VARIANTS[e], *named.get(e, {})]))
    unknown = [v for v in variants or [] if v not in names]
    if unknown:
        raise UserError(f"unknown variant {unknown[0]!r} for {', '.join(envs)}; valid: {', '.join(names)}")
    plan = []
    for env in (e for e in VARIANTS if e in envs):
        order = [*VARIANTS[env], *named.get(env, {})]
        chosen = {shared_variant(env, v) for v in (VARIANTS[env] if variants is None else variants) if v in order}
        plan += [(env, variant, seed) for variant in order if variant in chosen for seed in dict.fromkeys(seeds)]
    return plan
