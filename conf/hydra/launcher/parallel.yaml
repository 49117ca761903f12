# Local parallel sweeps with joblib: python -m tracking_rl.train -m hydra/launcher=parallel algo=ddpg,td3,per_ddpg seed=0,1,2
# Each job runs single-threaded (threads: 1), so n_jobs = cores is the right number.
defaults:
  - joblib
n_jobs: 2
prefer: processes
