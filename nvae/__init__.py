"""Library of the Newtonian VAE framework: distributions, networks, latent transitions, ELBO terms,
controllers and metrics. No entry points and no file I/O live here.

Shape convention, used everywhere: batch first, then time, ``(B, T, ...)``; images as float
``(..., 3, H, W)`` in [0, 1] inside the models and as uint8 ``(..., H, W, 3)`` on disk and from
the simulator. ``x_t`` is the latent position, ``v_t`` its velocity, ``u_t`` the action applied
between frames ``I_t`` and ``I_{t+1}``. Posteriors are prefixed ``q_``, priors and likelihoods ``p_``.
"""
