# E2C baseline (Watter et al. 2015), locally-linear latent dynamics; option: posterior diagonal|full|flow.
#   python train.py fit --config configs/e2c.yaml [--data.env pointmass] [--model.posterior flow]
# Every other argument keeps its default (python train.py fit --model.help E2C lists them).
model:
  class_path: models.E2C
