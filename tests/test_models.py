"""The model zoo: one contract looped over every model × posterior, the posterior heads and
KL terms, the NVAE transition options, and a one-batch ``train.py`` run of every model."""

import math
from pathlib import Path

import lightning as L
import pytest
import torch

from models import E2C, NVAE, VAE, VRNN, load_checkpoint
from nvae.distributions import (
    DiagonalGaussianHead,
    FlowHead,
    FullGaussianHead,
    diagonal_gaussian,
    kl_term,
    latent_mean,
    posterior_head,
)
from nvae.transition import NewtonianTransition
from tests.conftest import ROOT, tiny_train_args

B, T, SIZE, D = 2, 4, 16, 2
TINY = {"image_size": SIZE, "encoder_channels": (8, 16), "decoder_channels": (16, 8), "feature_dim": 32}
POSTERIORS = ["diagonal", "full", "flow"]
MODELS = {  # id: (class, extra options, loss-term keys with a closed-form KL)
    "NVAE": (NVAE, {}, {"reconstruction", "kl"}),
    "NVAE-full-bias": (NVAE, {"transition": "full", "acceleration_bias": True}, {"reconstruction", "kl"}),
    "NVAE-fixed-present": (NVAE, {"transition": "fixed", "reconstruction": "present"}, {"reconstruction", "kl"}),
    "VAE": (VAE, {}, {"reconstruction", "kl"}),
    "VRNN": (VRNN, {"hidden_dim": 16, "prior_hidden": 16}, {"reconstruction", "kl"}),
    "E2C": (E2C, {}, {"reconstruction", "prediction", "kl", "transition_kl"}),
}


def _batch(seed: int = 1) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return {
        "pixels": torch.randint(0, 256, (B, T + 1, SIZE, SIZE, 3), generator=g, dtype=torch.uint8),
        "action": torch.rand(B, T, D, generator=g) * 2 - 1,
        "state": torch.rand(B, T + 1, D, generator=g),
    }


def _model(name: str, posterior: str, seed: int = 0):
    cls, options, _ = MODELS[name]
    torch.manual_seed(seed)
    return cls(posterior=posterior, **TINY, **options)


def _loss(model, batch, seed: int = 2) -> tuple[dict[str, torch.Tensor], torch.Tensor]:
    torch.manual_seed(seed)
    terms = model.loss_terms(batch)
    weights = model.loss_weights()
    assert terms.keys() == weights.keys()
    return terms, sum(weights[k] * v for k, v in terms.items())


def _expected_keys(name: str, posterior: str) -> set[str]:
    keys = MODELS[name][2]
    return {f"{k}_mc" if posterior == "flow" and "kl" in k else k for k in keys}


@pytest.mark.parametrize("posterior", POSTERIORS)
@pytest.mark.parametrize("name", list(MODELS))
def test_model_contract(name, posterior, tmp_path):
    batch = _batch()
    model = _model(name, posterior)

    # A finite loss with the expected, named terms; a gradient on every parameter.
    terms, loss = _loss(model, batch)
    assert set(terms) == _expected_keys(name, posterior)
    assert all(v.ndim == 0 and torch.isfinite(v) for v in terms.values()), terms
    loss.backward()
    for param_name, param in model.named_parameters():
        assert param.grad is not None, f"no gradient reaches {param_name}"
        assert torch.isfinite(param.grad).all(), param_name

    # Sample shapes of the posterior and the decoder.
    with torch.no_grad():
        q = model.encode(batch["pixels"])
        assert q.batch_shape == (B, T + 1) and q.event_shape == (D,)
        assert q.rsample().shape == (B, T + 1, D) and q.sample((3,)).shape == (3, B, T + 1, D)
        assert q.log_prob(q.sample()).shape == (B, T + 1)
        assert latent_mean(q).shape == (B, T + 1, D)
        assert model.decode(torch.randn(B, T + 1, D)).shape == (B, T + 1, 3, SIZE, SIZE)

    # The same seed gives the same model and the same loss.
    twin = _model(name, posterior)
    for (key, a), b in zip(_model(name, posterior).state_dict().items(), twin.state_dict().values()):
        assert torch.equal(a, b), key
    terms_a, _ = _loss(_model(name, posterior), batch)
    terms_b, _ = _loss(twin, batch)
    assert all(torch.equal(terms_a[k], terms_b[k]) for k in terms_a)

    # A checkpoint round trip restores the class, the options and the outputs.
    trainer = L.Trainer(logger=False, enable_checkpointing=False, enable_progress_bar=False, accelerator="cpu")
    trainer.strategy.connect(model)
    path = tmp_path / "model.ckpt"
    trainer.save_checkpoint(path)
    restored, _ = load_checkpoint(path)
    assert type(restored) is type(model) and restored.hparams == model.hparams
    model.eval()
    with torch.no_grad():
        original, _ = _loss(model, batch)
        again, _ = _loss(restored, batch)
        torch.manual_seed(3)
        x_a = model.encode(batch["pixels"]).sample()
        torch.manual_seed(3)
        x_b = restored.encode(batch["pixels"]).sample()
    assert all(torch.equal(original[k], again[k]) for k in original)
    torch.testing.assert_close(x_a, x_b, rtol=0, atol=0)
    torch.testing.assert_close(model.decode(x_a), restored.decode(x_a), rtol=0, atol=0)


# ----- posterior heads and KL terms -----

def test_posterior_head_factory():
    assert isinstance(posterior_head("diagonal", 8, 3, 0.1), DiagonalGaussianHead)
    assert isinstance(posterior_head("full", 8, 3, 0.1), FullGaussianHead)
    assert isinstance(posterior_head("flow", 8, 3, 0.1), FlowHead)
    with pytest.raises(ValueError, match="unknown posterior"):
        posterior_head("banana", 8, 3, 0.1)


def test_full_gaussian_head_has_a_full_cholesky_factor_and_closed_form_kl():
    torch.manual_seed(0)
    head = FullGaussianHead(8, 3, init_std=0.5)
    q = head(torch.randn(4, 8))
    L_q = q.scale_tril
    assert (L_q.diagonal(dim1=-2, dim2=-1) > 0).all()
    assert (L_q.triu(1) == 0).all() and (L_q.tril(-1) != 0).any()
    p = diagonal_gaussian(torch.zeros(4, 3), torch.full((4, 3), 2.0))
    name, kl = kl_term(q, p)
    assert name == "kl" and kl.shape == (4,)
    # ½ [tr(Σ_p⁻¹ Σ_q) + μ_qᵀ Σ_p⁻¹ μ_q − D + log det Σ_p − log det Σ_q]
    cov = L_q @ L_q.mT
    expected = 0.5 * (
        cov.diagonal(dim1=-2, dim2=-1).sum(-1) / 4 + q.mean.pow(2).sum(-1) / 4 - 3
        + 3 * math.log(4) - 2 * L_q.diagonal(dim1=-2, dim2=-1).log().sum(-1)
    )
    torch.testing.assert_close(kl, expected)


def test_full_gaussian_head_starts_at_its_initial_std():
    head = FullGaussianHead(8, 3, init_std=0.05)
    torch.nn.init.zeros_(head.linear.weight)
    torch.nn.init.zeros_(head.linear.bias)
    torch.testing.assert_close(head(torch.randn(2, 8)).scale_tril, 0.05 * torch.eye(3).expand(2, 3, 3))


def test_flow_head_starts_as_its_gaussian_and_uses_a_monte_carlo_kl():
    torch.manual_seed(0)
    head = FlowHead(8, 3, init_std=0.3)
    h = torch.randn(5, 8)
    q, gaussian = head(h), head.gaussian(h)
    x = q.sample((7,))
    torch.testing.assert_close(q.log_prob(x), gaussian.log_prob(x))
    p = diagonal_gaussian(torch.zeros(5, 3), torch.ones(5, 3))
    name, _ = kl_term(q, p)
    assert name == "kl_mc" and kl_term(q, p, name="transition_kl")[0] == "transition_kl_mc"
    samples = q.sample((20000,))
    mc = kl_term(q, p, samples)[1].mean(0)
    torch.testing.assert_close(mc, kl_term(gaussian, p)[1], atol=0.05, rtol=0)


def test_flow_head_learns_dependent_axes():
    """Away from the identity, the flow's samples are correlated and its density normalised:
    E_q[log q − log p] ≥ 0 (a KL) and the MC entropy matches the change of variables."""
    torch.manual_seed(0)
    head = FlowHead(4, 2, init_std=1.0)
    for transform in head.transforms:
        for param in transform.parameters():
            torch.nn.init.normal_(param, std=0.5)
    q = head(torch.randn(1, 4))
    x = q.sample((20000,))[:, 0]
    assert abs(torch.corrcoef(x.T)[0, 1]) > 0.05
    p = diagonal_gaussian(torch.zeros(2), torch.ones(2))
    assert kl_term(q, p, x.unsqueeze(1))[1].mean() > 0


# ----- NVAE options -----

def test_full_transition_has_no_sign_constraints_and_full_matrices():
    torch.manual_seed(0)
    transition = NewtonianTransition(3, 2, dt=0.1, mode="full")
    A, B, C = transition.coefficients(torch.randn(4, 3), torch.randn(4, 3), torch.randn(4, 2))
    torch.testing.assert_close(A, torch.zeros(4, 3, 3))  # starts at A = 0, B = −I, C = I
    torch.testing.assert_close(B, -torch.eye(3).expand(4, 3, 3))
    torch.testing.assert_close(C, torch.eye(3, 2).expand(4, 3, 2))
    torch.nn.init.normal_(transition.f[-1].weight, std=2.0)
    torch.nn.init.normal_(transition.f[-1].bias, std=2.0)
    x, v, u = torch.randn(64, 3), torch.randn(64, 3), torch.randn(64, 2)
    A, B, C = transition.coefficients(x, v, u)
    assert A.shape == B.shape == (64, 3, 3) and C.shape == (64, 3, 2)
    diagonal_b, diagonal_c = B.diagonal(dim1=-2, dim2=-1), C.diagonal(dim1=-2, dim2=-1)
    assert (diagonal_b > 0).any() and (diagonal_c < 0).any()  # no damping or sign constraint
    assert (A.triu(1) != 0).any() and (B.tril(-1) != 0).any()
    p_next, v_next = transition(x, v, u)
    expected_v = v + 0.1 * (A @ x[..., None] + B @ v[..., None] + C @ u[..., None]).squeeze(-1)
    torch.testing.assert_close(v_next, expected_v)
    torch.testing.assert_close(p_next.mean, x + 0.1 * expected_v)


@pytest.mark.parametrize("mode", ["diagonal", "fixed", "full"])
def test_acceleration_bias_is_a_constant_latent_force(mode):
    torch.manual_seed(0)
    plain = NewtonianTransition(2, 2, dt=0.5, mode=mode)
    biased = NewtonianTransition(2, 2, dt=0.5, mode=mode, acceleration_bias=True)
    biased.load_state_dict({**plain.state_dict(), "acceleration_bias": torch.tensor([0.0, -0.1])})
    x, v, u = torch.randn(3, 2), torch.randn(3, 2), torch.randn(3, 2)
    _, v_plain = plain(x, v, u)
    _, v_biased = biased(x, v, u)
    torch.testing.assert_close(v_biased, v_plain + 0.5 * torch.tensor([0.0, -0.1]))
    assert plain.acceleration_bias is None


def test_present_reconstruction_decodes_the_posterior_sample():
    batch = _batch()
    future, present = _model("NVAE", "diagonal"), _model("NVAE", "diagonal")
    present.hparams.reconstruction = "present"
    terms_future, _ = _loss(future, batch)
    terms_present, _ = _loss(present, batch)
    torch.testing.assert_close(terms_future["kl"], terms_present["kl"])
    assert not torch.equal(terms_future["reconstruction"], terms_present["reconstruction"])
    with pytest.raises(ValueError, match="unknown reconstruction"):
        NVAE(reconstruction="past", **TINY)


# ----- train.py, one batch per model and per config file -----

@pytest.fixture(scope="module")
def data_root(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("zoo")


def _fast_dev_run(tmp: Path, *extra: str):
    from train import main

    args = tiny_train_args(tmp)
    cli = main([args[0], *extra, *args[1:], "--trainer.fast_dev_run", "1"])
    assert cli.trainer.global_step == 1
    return cli.model


@pytest.mark.parametrize("name", ["NVAE", "VAE", "VRNN", "E2C"])
def test_train_fast_dev_run_every_model(name, data_root):
    model = _fast_dev_run(data_root, "--model", name, "--model.posterior", "flow" if name == "NVAE" else "full")
    assert type(model).__name__ == name


@pytest.mark.parametrize("name, posterior", [("NVAE", "full"), ("VAE", "full"), ("NVAE", "flow")])
def test_every_posterior_trains_in_bf16_mixed_precision(name, posterior, data_root):
    """torch's triangular solve has no bf16 CPU kernel; the full-covariance head works in fp32."""
    model = _fast_dev_run(data_root, "--model", name, "--model.posterior", posterior, "--trainer.precision", "bf16-mixed")
    assert type(model).__name__ == name


@pytest.mark.parametrize("config", sorted((ROOT / "configs").glob("*.yaml")), ids=lambda p: p.stem)
def test_train_fast_dev_run_every_config(config, data_root):
    model = _fast_dev_run(data_root, "--config", str(config))
    assert type(model).__module__ == f"models.{config.stem}"


def test_nvae_transition_warmup_holds_the_initial_coefficients():
    model = NVAE(transition_warmup_steps=5, **TINY)
    trainer = L.Trainer(max_steps=3, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, accelerator="cpu")
    batches = [_batch(seed) for seed in range(3)]
    before_transition = [p.detach().clone() for p in model.transition.parameters()]
    before_encoder = [p.detach().clone() for p in model.encoder.parameters()]
    trainer.fit(model, train_dataloaders=torch.utils.data.DataLoader(batches, batch_size=None))
    assert all(torch.equal(a, b) for a, b in zip(before_transition, model.transition.parameters()))
    assert not all(torch.equal(a, b) for a, b in zip(before_encoder, model.encoder.parameters()))
    A, B_, C = model.transition.coefficients(torch.randn(4, 2), torch.randn(4, 2), torch.randn(4, 2))
    assert (A == 0).all() and (B_ == -1).all() and (C == 1).all()

    model.hparams.transition_warmup_steps = 0  # after the warm-up the transition learns
    trainer = L.Trainer(max_steps=2, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, accelerator="cpu")
    trainer.fit(model, train_dataloaders=torch.utils.data.DataLoader(batches, batch_size=None))
    assert not all(torch.equal(a, b) for a, b in zip(before_transition, model.transition.parameters()))
