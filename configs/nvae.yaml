# Newtonian VAE (Jaques et al. 2021); options: posterior diagonal|full|flow, transition diagonal|fixed|full, acceleration_bias, reconstruction future|present.
#   python train.py fit --config configs/nvae.yaml [--data.env pointmass] [--model.posterior flow]
# Every other argument keeps its default (python train.py fit --model.help NVAE lists them).
model:
  class_path: models.NVAE
