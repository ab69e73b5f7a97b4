# fo-quad montecarlo --config docs/tuning/montecarlo_tuned.yaml --explain-losses --out montecarlo_tuned
# Each law's gains tuned on the four Table 19 cells (for RMSE alone, and for RMSE plus
# 0.05 x mean control RMS), flown beside the published gains and our variant's defaults on the
# 200 samples of the default study (config/montecarlo.yaml's distributions, seed 0): do gains
# tuned on four cells hold on a vehicle that is not the nominal one? rbf_adfobc_robust was
# tuned on 16 vehicles of this distribution drawn with seed 1 (tune_rbf_adfobc_robust.yaml),
# so these 200 are vehicles its tune never saw; rbf_adfobc_robust32 likewise on 32 vehicles of seed 1
# (tune_rbf_adfobc_robust32.yaml), rbf_adfobc_longdelay on 24 vehicles of seed 1 with delays of
# 0.10-0.15 s (tune_rbf_adfobc_longdelay.yaml), rbf_adfobc_minimax on rbf_adfobc_robust's 16 with
# the worst vehicle as the cost (tune_rbf_adfobc_minimax.yaml).
montecarlo:
  samples: 200
  seed: 0
  laws: [lqr, fopid, rbf_adfobc]
  variants:
    lqr_tuned: {file: lqr_tuned.yaml}
    lqr_effort: {file: lqr_tuned_effort.yaml}
    fopid_tuned: {file: fopid_tuned.yaml}
    fopid_effort: {file: fopid_tuned_effort.yaml}
    rbf_adfobc_tuned: {file: rbf_adfobc_tuned.yaml}
    rbf_adfobc_effort: {file: rbf_adfobc_tuned_effort.yaml}
    rbf_adfobc_robust: {file: rbf_adfobc_tuned_robust.yaml}
    rbf_adfobc_robust32: {file: rbf_adfobc_tuned_robust32.yaml}
    rbf_adfobc_longdelay: {file: rbf_adfobc_tuned_longdelay.yaml}
    rbf_adfobc_minimax: {file: rbf_adfobc_tuned_minimax.yaml}
