"""The contract of models.base.LatentModel, looped over every model × posterior: named loss terms
matching their weights, gradients on every parameter, the distribution and image shapes, seeded
reproducibility and a checkpoint round trip through models.load_checkpoint."""

import lightning as L
import pytest
import torch
from conftest import B, D, MODELS, POSTERIORS, SIZE, T, TINY_MODEL, seeded_loss, tiny_batch, tiny_model

from models import NVAE, load_checkpoint
from nvae.distributions import latent_mean


def _expected_keys(name: str, posterior: str) -> set[str]:
    keys = MODELS[name][2]
    return {f"{k}_mc" if posterior == "flow" and "kl" in k else k for k in keys}


@pytest.mark.parametrize("posterior", POSTERIORS)
@pytest.mark.parametrize("name", list(MODELS))
def test_model_contract(name, posterior, tmp_path):
    """Every model with every posterior: finite loss terms named as the configuration says, a
    gradient on every parameter, the posterior's and the decoder's shapes, the same model and
    loss from the same seed, and a checkpoint that restores the class, the options and the
    outputs exactly."""
    batch = tiny_batch()
    model = tiny_model(name, posterior)

    # A finite loss with the expected, named terms; a gradient on every parameter.
    terms, loss = seeded_loss(model, batch)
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
    twin = tiny_model(name, posterior)
    for (key, a), b in zip(tiny_model(name, posterior).state_dict().items(), twin.state_dict().values()):
        assert torch.equal(a, b), key
    terms_a, _ = seeded_loss(tiny_model(name, posterior), batch)
    terms_b, _ = seeded_loss(twin, batch)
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
        original, _ = seeded_loss(model, batch)
        again, _ = seeded_loss(restored, batch)
        torch.manual_seed(3)
        x_a = model.encode(batch["pixels"]).sample()
        torch.manual_seed(3)
        x_b = restored.encode(batch["pixels"]).sample()
    assert all(torch.equal(original[k], again[k]) for k in original)
    torch.testing.assert_close(x_a, x_b, rtol=0, atol=0)
    torch.testing.assert_close(model.decode(x_a), restored.decode(x_a), rtol=0, atol=0)


def test_each_submodule_trains_at_its_own_learning_rate():
    """The decoder at decoder_lr, the NVAE's transition at transition_lr, every other parameter at
    lr, and each parameter in exactly one Adam group."""
    from models import NVAE

    model = NVAE(image_size=16, encoder_channels=(8, 16), decoder_channels=(16, 8), feature_dim=32,
                 lr=1e-3, decoder_lr=3e-3, transition_lr=1e-4)
    groups = model.configure_optimizers().param_groups
    lr_of = {id(p): group["lr"] for group in groups for p in group["params"]}
    assert sum(len(group["params"]) for group in groups) == len(lr_of) == len(list(model.parameters()))
    assert {lr_of[id(p)] for p in model.transition.parameters()} == {1e-4}
    assert {lr_of[id(p)] for p in model.decoder.parameters()} == {3e-3}
    assert {lr_of[id(p)] for p in [*model.encoder.parameters(), *model.posterior.parameters()]} == {1e-3}


def test_validation_re_estimates_the_batch_norm_statistics_on_training_frames(tmp_path):
    """Before validation the encoder's running statistics become the mean and variance of its
    features on the training frames, whatever the running averages held before."""
    from data_gen import SequenceDataModule
    from models import NVAE
    from nvae.images import pixels_to_tensor

    datamodule = SequenceDataModule(episodes=8, steps=6, image_size=16, seq_len=4, batch_size=4, val_fraction=0.25,
                                    root=str(tmp_path), workers=1)
    model = NVAE(image_size=16, encoder_channels=(8, 16), decoder_channels=(16, 8), feature_dim=32)
    norm = model.encoder.head[2]
    norm.running_mean.fill_(5.0)
    norm.running_var.fill_(9.0)
    trainer = L.Trainer(logger=False, enable_progress_bar=False, enable_checkpointing=False, limit_val_batches=1,
                        enable_model_summary=False)
    trainer.validate(model, datamodule=datamodule, verbose=False)
    pixels = datamodule.train_episodes()["pixels"].flatten(0, 1)  # 42 frames: all of them are used
    with torch.no_grad():
        images = pixels_to_tensor(pixels).contiguous(memory_format=torch.channels_last)
        features = model.encoder.head[:2](model.encoder.convs(images))
    torch.testing.assert_close(norm.running_mean, features.mean(0), atol=1e-5, rtol=1e-4)
    torch.testing.assert_close(norm.running_var, features.var(0), atol=1e-5, rtol=1e-4)


def test_the_drawing_decoder_learns_alone_from_standardised_latent_means():
    """A drawing step moves the drawing decoder's parameters and no other, in drawing_updates Adam
    steps of its own optimiser at drawing_lr, which the model's optimiser leaves out; its input is
    standardised by the first step's latent means and std; the encoder's batch-norm statistics
    are not moved by it."""
    batch = tiny_batch()
    torch.manual_seed(0)
    model = NVAE(**TINY_MODEL, drawing_frames=6, drawing_lr=2e-3, drawing_stem_hidden=8, drawing_updates=3)
    model.train()
    norm = model.encoder.head[2]
    running = norm.running_mean.clone()
    before = {name: param.detach().clone() for name, param in model.named_parameters()}
    torch.manual_seed(5)
    loss = model.drawing_step(model.drawing_pixels(batch))
    assert loss.ndim == 0 and torch.isfinite(loss) and not loss.requires_grad
    torch.testing.assert_close(norm.running_mean, running, rtol=0, atol=0)
    assert model.encoder.training and model.posterior.training
    for name, param in model.named_parameters():
        assert (not torch.equal(param, before[name])) == name.startswith("drawing_decoder."), name
    optimiser = model.drawing_optimiser()
    assert optimiser.param_groups[0]["lr"] == 2e-3
    assert {int(state["step"]) for state in optimiser.state.values()} == {3}
    model.eval()
    frames = batch["pixels"].flatten(0, 1)
    torch.manual_seed(5)
    with torch.no_grad():
        x = latent_mean(model.encode(frames[torch.randint(len(frames), (18,))]))
    encoding = model.drawing_decoder.encoding
    torch.testing.assert_close(encoding.loc, x.mean(0))
    torch.testing.assert_close(encoding.scale, x.std(0))
    drawing = {id(p) for p in model.drawing_decoder.parameters()}
    assert not any(id(p) in drawing for group in model.configure_optimizers().param_groups for p in group["params"])


def test_a_resumed_run_keeps_the_drawing_decoders_optimiser_state():
    """The drawing decoder's Adam state travels in the checkpoint and is loaded into the optimiser
    that the resumed model makes."""
    batch = tiny_batch()
    torch.manual_seed(0)
    model = NVAE(**TINY_MODEL, drawing_frames=4, drawing_stem_hidden=8, drawing_updates=2)
    model.train()
    model.drawing_step(model.drawing_pixels(batch))
    checkpoint = {}
    model.on_save_checkpoint(checkpoint)
    resumed = NVAE(**TINY_MODEL, drawing_frames=4, drawing_stem_hidden=8, drawing_updates=2)
    resumed.on_load_checkpoint(checkpoint)
    state = resumed.drawing_optimiser().state_dict()
    saved = model.drawing_optimiser().state_dict()
    assert len(state["state"]) == len(saved["state"]) > 0
    for index, moments in saved["state"].items():
        torch.testing.assert_close(state["state"][index]["exp_avg"], moments["exp_avg"])
        assert int(state["state"][index]["step"]) == 2


def test_the_drawing_decoder_draws_its_frames_from_the_whole_training_set(tmp_path):
    """In a trainer the drawing decoder's steps fit drawing_updates · drawing_frames frames drawn
    from every frame of the training episodes, not from the batch's; outside one, from the
    batch's."""
    from types import SimpleNamespace

    from data_gen import SequenceDataModule

    datamodule = SequenceDataModule(episodes=8, steps=6, image_size=16, seq_len=4, batch_size=4, val_fraction=0.25,
                                    root=str(tmp_path), workers=1)
    datamodule.prepare_data()
    datamodule.setup()
    model = NVAE(image_size=16, encoder_channels=(8, 16), decoder_channels=(16, 8), feature_dim=32, drawing_frames=4,
                 drawing_updates=5)
    batch = next(iter(datamodule.train_dataloader()))
    in_batch = {frame.numpy().tobytes() for frame in batch["pixels"].flatten(0, 1)}
    alone = model.drawing_pixels(batch)
    assert alone.shape == (20, 16, 16, 3) and all(frame.numpy().tobytes() in in_batch for frame in alone)
    model._trainer = SimpleNamespace(datamodule=datamodule)
    torch.manual_seed(0)
    pixels = model.drawing_pixels(batch)
    assert pixels.shape == (20, 16, 16, 3) and pixels.dtype == torch.uint8
    training = datamodule.train_episodes()["pixels"].flatten(0, 1)
    seen = {frame.numpy().tobytes() for frame in training}
    assert all(frame.numpy().tobytes() in seen for frame in pixels)
    assert any(frame.numpy().tobytes() not in in_batch for frame in pixels)


@pytest.mark.parametrize("frames", [-1, 1])
def test_a_drawing_decoder_needs_at_least_two_frames(frames):
    with pytest.raises(ValueError, match="drawing_frames"):
        NVAE(**TINY_MODEL, drawing_frames=frames)


def test_a_drawing_decoder_takes_at_least_one_step():
    with pytest.raises(ValueError, match="drawing_updates"):
        NVAE(**TINY_MODEL, drawing_frames=4, drawing_updates=0)
