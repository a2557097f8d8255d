"""eval.observability: the decoder Jacobians, and the command line on the tiny checkpoint."""

import json

import numpy as np
import torch

from data_gen.rendering import encode_states
from eval import observability
from eval.latent_map import grid_states
from eval.observability import decoder_jacobians
from nvae.metrics import jacobian_spectrum


def test_observability_rank_drops_by_one_for_a_decoder_that_ignores_an_axis():
    torch.manual_seed(0)
    latents = torch.randn(6, 3)

    def decoder_for(mask):
        linear = torch.nn.Linear(3, 3 * 4 * 4)
        return lambda x: torch.tanh(linear(x * mask)).reshape(*x.shape[:-1], 3, 4, 4)

    full = decoder_for(torch.ones(3))
    blind = decoder_for(torch.tensor([1.0, 0.0, 1.0]))
    rank_full = jacobian_spectrum(decoder_jacobians(full, latents)).rank
    rank_blind = jacobian_spectrum(decoder_jacobians(blind, latents)).rank
    assert rank_full.tolist() == [3] * 6 and rank_blind.tolist() == [2] * 6
    expected = torch.autograd.functional.jacobian(lambda x: full(x[None]).flatten(), latents[0])
    assert torch.allclose(decoder_jacobians(full, latents[:1])[0], expected, atol=1e-6)


def test_observability_cli_end_to_end(trained, tiny_checkpoint, tmp_path, capsys):
    """The singular values and ranks are those of the decoder Jacobians at the latent means of the
    3 × 3 grid (relative tolerance 1e-3), and the histogram counts those ranks; progress bars on
    stderr count the states rendered, the batches encoded and the Jacobians."""
    observability.main([str(tiny_checkpoint), "--out", str(tmp_path), "--grid", "3"])
    err = capsys.readouterr().err
    assert "rendering held-out states" in err and "state/s" in err
    assert "encoding held-out states" in err and "decoder Jacobians" in err
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["num_states"] == 9 and (tmp_path / "observability.png").stat().st_size > 0
    model, env, _ = trained
    latents = encode_states(model, env, grid_states(env.state_low, env.state_high, 3))
    spectrum = jacobian_spectrum(decoder_jacobians(model.decoder, latents), rtol=1e-3)
    np.testing.assert_allclose(saved["singular_values"], spectrum.singular_values, rtol=1e-4, atol=1e-7)
    assert saved["rank"] == spectrum.rank.tolist()
    assert saved["rank_histogram"] == np.bincount(spectrum.rank, minlength=model.latent_dim + 1).tolist()
