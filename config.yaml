# tdbn default configuration: the three experiments of the thesis (chapter 5).
# Validated against workflow/schemas/config.schema.yaml at start-up.

# Where the CMU files are found, as subjects/<SS>/<file> (the database's own layout).
# The environment variable TDBN_CMU_ROOT overrides this; so does
# `snakemake --config cmu_root=...`. Missing files are downloaded from cmu_url.
cmu_root: data/cmu
cmu_url: http://mocap.cs.cmu.edu

# The one integer every random draw of a run derives from.
seed: 0

# Model frame rate; the AMC files are 120 fps, so every 3rd frame is kept.
fps: 40

# Shared by every experiment unless the experiment overrides a key.
defaults:
  rbm:
    hidden_per_part: 30
    learning_rate: 0.001
    momentum: 0.9
    weight_decay: 0.0002
    batch_size: 10
    epochs: 1000
    cd_k: 1
    # Both trainings run in single precision (the stored models are float64). The random
    # stream is float64's, so the models differ from a float64 training by rounding only:
    # study `training_precision` trains float64 beside it on seeds 0-4, and none of the
    # 215 claims with a target changes its verdict. The RBM trains about 1.4x and the
    # CRBM about 1.7x faster (`python -m tdbn bench`).
    precision: float32
  crbm:
    order: 3
    hidden: 20
    learning_rate: 0.001
    momentum: 0.9
    weight_decay: 0.0002
    batch_size: 10
    epochs: 100
    cd_k: 1
    precision: float32
  # The baselines (model: visible_crbm, taylor_2layer; DESIGN.md "Baselines"): Taylor, Hinton
  # and Roweis's CRBM on the angles (visible_crbm:) and the second CRBM of their two-layer
  # model (crbm2:). The schema's defaults are their published point, each from its source:
  # - hidden 150 per layer, order 3 per layer: their public CRBM code for NIPS 2006 and JMLR
  #   2011 (its demo script: numhid1 = numhid2 = 150, n1 = n2 = 3);
  # - learning rate 1e-3 of the weights, the biases and the past-to-hidden weights, weight
  #   decay 2e-4, momentum 0.9, CD-1: the same code's gaussiancrbm.m and binarycrbm.m
  #   (epsilonw = epsilonbi = epsilonbj = epsilonB = 1e-3, wdecay 2e-4, mom 0.9; it turns
  #   the momentum on after 5 epochs, ours from the first);
  # - the autoregressive weights at a tenth of that, 1e-4: the rate the public code of their
  #   factored CRBM (ICML 2009, the JMLR 2011 paper's second model) gives its autoregressive
  #   weights (epsilonvisfacA = epsilonpastfacA = epsilonfeatfacA = 1e-4 against 1e-3); the
  #   CRBM demo itself trains them at 1e-3 (epsilonA): the variants *_ar1e3 of study baselines;
  # - 30 Gibbs iterations per generated frame, binary hidden samples, the visibles set to their
  #   mean, then a mean-field pass: the demo's gen.m and gen_crbm.m (numGibbs = 30);
  # - 200 hidden units per layer: Taylor's thesis (chapter 4.5, a third-order CRBM of 200
  #   units on walking and running; a two-layer model with 200 per layer): variants *_hidden200.
  # Departures, with why: order 3 is 0.1 s at the demo's 30 fps, and order 4 spans it at our
  # 40 fps (variants *_order4); minibatches of 10 and 1000 epochs below, for the demo's 100
  # and 2000 epochs (numepochs = 2000).
  visible_crbm:
    # minibatches of 10, not 100: our clips are 115-290 frames, where 100 would give one or
    # two updates an epoch; 10 gives 12-29 (the demo's data gave dozens), so 1000 epochs
    # make five times the demo's updates
    batch_size: 10
    epochs: 1000
    # single precision, as the TDBN's trainings (the random stream is float64's)
    precision: float32
  crbm2:
    # as visible_crbm's, for the same reason
    batch_size: 10
    epochs: 1000
    precision: float32
  generate:
    mode: mean_field
    # Gibbs alternations per frame when the top layer is free (the walk experiment).
    # 1 and 10 give the same walk metrics to 4 digits (the free top units' weights
    # stay small), and 1 is ten times cheaper.
    gibbs_iterations: 1
    # Single precision for the generator's products and states too. Study `precision`
    # runs float64 beside it on seeds 0-4: no claim moves
    # by more than 1e-5 and none changes its verdict, while a frame's (order*H, H)
    # product reads half the bytes (one stream about 1.2x, 100 streams about 1.8x
    # faster; `python -m tdbn bench`).
    precision: float32

experiments:
  walk:
    clips:
      - name: walk
        asf: subjects/02/02.asf
        amc: subjects/02/02_01.amc
        start: 0
        stop: null
        sha256: 1503c481f4726e640c77888f0c841dd3be0694684bcd32296cf53685c6fc1492
        asf_sha256: c9f5ff45b4437b279f58b95dacf017afd3135373096274df69436a9354d796cf
    control:
      scheme: none
    # Departs from the thesis (which adds no noise): Gaussian noise of std 0.4 on the
    # CRBM's past states during training only (crbm.history_noise, clipped to [0, 1]: a
    # denoising history) widens the walk cycle's basin. On the RBM of the thesis's budget (study
    # rbm_seeds' walk_thesis_budget), perturbed walks back within 2 s over seeds 0-4: 100/100/52/100/100 of 100 (without it: 100/97/98/79/83); period 0.94-0.99
    # of training. Seed 2's model grows a second attractor 0.59 from the walk cycle that 48
    # of its runs end on. Std 0.2/0.3/0.35 leave 2-3 seeds under 95, 0.45/0.5/0.55 only
    # seed 2 (46/33/25), 0.6 brings all 100 back on every seed but slows seed 2's period to
    # 1.12x.
    crbm:
      history_noise: 0.4
    # Departs from the thesis's 1000 epochs (our rate 1e-3; the thesis gives none): the RBM
    # trained 10000 epochs at 3e-3. At 1000 epochs of 1e-3 it is still learning: its round
    # trip loses part of each swing, and the CRBM over those codes walks with some channels
    # swinging a third too far (periodic amplitude up to 1.32-1.38 of training) and a basin
    # that seed 2 leaves (52 of 100 perturbed walks back). Study rbm_seeds over seeds 0-9:
    # every perturbed walk back on every seed, amplitude 1.17-1.30 at the highest channel
    # and 0.81-0.89 at the lowest, the right leg filled in with 7.6-8.2 degrees RMS (from
    # 7.9-8.9); 3000 epochs at 3e-3 leave one seed at 79 (study bottom_rbm has the budgets
    # around it, study thesis the thesis's).
    rbm:
      epochs: 10000
      learning_rate: 0.003
    scenarios:
      walk_long:
        seconds: 60
      # the walk held 10 s from its clip, as in walk_run: its second half is measured
      # against the training walk (metrics/summary.csv, group fidelity)
      walk_held:
        start: walk
        seconds: 10
      # Noise of std 1 on the hidden probabilities (clipped to [0, 1]) starts the runs a
      # median 0.45-0.48 away from the cycle; all but 0-3 of 100 are back within 0.15 in
      # 2 s. With std 2 (median 0.55-0.68 away) 83-99 are back in 2 s and all in 3 s.
      perturbed:
        runs: 100
        seconds: 2
        initial_noise: 1.0
      left_leg_shift:
        seconds: 10
        replay:
          part: left_leg
          from_frame: 100
          delay_cycles: 0.5
    # Filling in missing joints (Taylor, Hinton and Roweis 2006): another walk of subject 2
    # with each part missing from `from_frame` (model rate) to the end, filled by every
    # method; results/walk/fill/metrics.csv and right_hip.png.
    fill_in:
      asf: subjects/02/02.asf
      amc: subjects/02/02_02.amc
      sha256: 2ece9e0c7791c5c0fef5a951eccfe7e985caeb734667b1d1ea089cfedffd8a6e
      asf_sha256: c9f5ff45b4437b279f58b95dacf017afd3135373096274df69436a9354d796cf
      from_frame: 40
      parts: [right_leg, upper_body]
      methods: [tdbn, nearest, scaled_nearest]
      # tdbn: alternations per frame; 2 to 20 give the same errors to 3 digits (the top
      # layer's weights are small), 1 differs in the 4th.
      iterations: 5
      mode: mean_field
      # Departs from the thesis's recursion in two ways. Each observed z-score of 02_02 is
      # clipped to the range of its training z-scores (another take's pose can lie outside
      # what the RBM saw), and the right leg's hidden units keep the CRBM's prediction instead
      # of the up-pass of the leg decoded from it: that extra round trip per frame shrinks the
      # swing, and the shrinkage compounds through the past. Together they lower both errors
      # of the right leg and the cumulative error of the upper body on every seed of the
      # robustness study; the upper body's RMS error rises a little with the predicted state.
      # The robustness study's fill.csv has every cell's errors beside nearest neighbour's
      # (docs/studies.md); `python -m tdbn fill --observed raw --missing-state encoded`
      # (study thesis's walk) is the thesis's recursion.
      observed: clipped
      missing_state: predicted

  # The walk experiment with the root's own motion learned (root: velocity): six more
  # visible channels of the trunk part (forward and lateral step, height, turn, pitch, roll
  # of the pelvis in the body frame; Taylor et al. 2007), integrated when placing the
  # motion, so the exported walk travels. metrics/summary.csv adds its pace against the
  # training walk's, and its fidelity group the feet's skating share and slide speed; the
  # other rows compare with `walk` (root: none).
  walk_root:
    root: velocity
    # Departs from the thesis's unit-variance Gaussian: visibles of std 0.5 (rbm.visible_std).
    # The root channels make the unit-variance RBM's round trip lose part of every swing, and
    # the closed loop then walks damped (periodic amplitude under 0.8 on some channels). The
    # sharper Gaussian makes the hidden units explain more of each frame: the round trip keeps
    # more of the swing, the generated walk's periodic amplitude comes into [0.8, 1.25] and
    # more perturbed walks come back. The feet still slide. The robustness study has the
    # shipped walk_root's numbers per seed; study bottom_rbm (`snakemake study_bottom_rbm`,
    # docs/studies.md) sets the unit-variance walk_root and other visible stds beside it.
    # Trained 10000 epochs at 3e-3, as the walk (see there): over seeds 0-9 (study rbm_seeds)
    # every perturbed walk comes back on every seed (at 1000 epochs of 1e-3, seeds 1 and 9
    # bring back 62 and 78 of 100) and the period, the left leg's return and the shift's
    # leap hold on all ten. The feet still slide.
    rbm:
      visible_std: 0.5
      epochs: 10000
      learning_rate: 0.003
    clips:
      - name: walk
        asf: subjects/02/02.asf
        amc: subjects/02/02_01.amc
        start: 0
        stop: null
        sha256: 1503c481f4726e640c77888f0c841dd3be0694684bcd32296cf53685c6fc1492
        asf_sha256: c9f5ff45b4437b279f58b95dacf017afd3135373096274df69436a9354d796cf
    control:
      scheme: none
    scenarios:
      walk_long:
        seconds: 60
      # the walk held 10 s from its clip, as in walk_run: its second half is measured
      # against the training walk (metrics/summary.csv, group fidelity)
      walk_held:
        start: walk
        seconds: 10
      perturbed:
        runs: 100
        seconds: 2
        initial_noise: 1.0
      left_leg_shift:
        seconds: 10
        replay:
          part: left_leg
          from_frame: 100
          delay_cycles: 0.5

  walk_run:
    clips:
      - name: walk
        asf: subjects/02/02.asf
        amc: subjects/02/02_01.amc
        start: 0
        stop: null
        sha256: 1503c481f4726e640c77888f0c841dd3be0694684bcd32296cf53685c6fc1492
        asf_sha256: c9f5ff45b4437b279f58b95dacf017afd3135373096274df69436a9354d796cf
      - name: run
        asf: subjects/02/02.asf
        amc: subjects/02/02_03.amc
        start: 0
        stop: null
        sha256: 07df256876f0941ea464083162503790a05ffa021fd6d6d5b2c22ac98127762a
        asf_sha256: c9f5ff45b4437b279f58b95dacf017afd3135373096274df69436a9354d796cf
    control:
      scheme: gait   # every unit of the 2nd hidden layer (crbm.hidden of them) holds g
      levels: {walk: 0.0, run: 1.0}
    # Two control units, their CRBM trained on a noisy history. The size of the
    # control layer is a gain on the gait parameter: 20 units (the thesis's count) switch
    # in one leap with almost no hysteresis; 1 unit keeps a wide bistable range but
    # completes run -> walk only in 40-51 frames; 2 units on the clean history complete
    # both in 12-23 frames but are monostable (the ramps' hysteresis is lag). Departing
    # from the thesis, each training minibatch adds Gaussian noise to the past hidden
    # states (crbm.history_noise; the thesis trains on the clean past): the model learns
    # to pull a perturbed history back onto each gait's cycle, and, at the thesis's 100
    # epochs, keeps a bistable range. With noise 0.3 on the RBM of the thesis's budget
    # (1000 epochs of 1e-3; study rbm_seeds' gait_thesis_budget_noise0p3), over seeds 0-4: complete transitions
    # 10-13 frames walk -> run and 14-18 run -> walk, hysteresis 0.30-0.34, bistable
    # range agrees with the ramps, leap <= 0.3 (noise 0.25 also 5/5; 0.2 and 0.4 lose a
    # seed or two; 150 or more epochs lose the bistable range or a run -> walk).
    # Departing from the thesis's 1000 epochs (our rate 1e-3) too, the RBM trains 3000 epochs
    # at 3e-3, and the CRBM's history noise is 0.25 over its codes: over seeds 0-9 (study
    # rbm_seeds) every claim holds on all ten, where the shorter training and noise 0.3
    # leave three seeds that never complete run -> walk and one that takes 271 frames; run ->
    # walk completes in 9-16 frames, walk -> run in 14-20, hysteresis 0.42-0.48. The run
    # swings further (periodic amplitude 0.40-0.47 at its lowest channel, from 0.26-0.32) and
    # the walk's lowest channel less far (0.60-0.88, from 0.72-0.88).
    rbm:
      epochs: 3000
      learning_rate: 0.003
    crbm:
      hidden: 2
      learning_rate: 0.003
      epochs: 100
      history_noise: 0.25
    scenarios:
      # each gait held 10 s from its own clip: the second half is the gait's steady cycle,
      # the reference of the complete transition (3 s of walk from the clip's start are
      # still 0.45-0.75 away from where the walk settles, so they cannot serve)
      walk_held:
        start: walk
        schedule:
          - {hold: walk, seconds: 10}
      run_held:
        start: run
        schedule:
          - {hold: run, seconds: 10}
      walk_to_run:
        start: walk
        schedule:
          - {hold: walk, seconds: 3}
          - {hold: run, seconds: 7}
      run_to_walk:
        start: run
        schedule:
          - {hold: run, seconds: 3}
          - {hold: walk, seconds: 7}
      ramp_up:
        start: walk
        schedule:
          - {hold: walk, seconds: 2}
          - {ramp: run, seconds: 5}
          - {hold: run, seconds: 3}
      ramp_down:
        start: run
        schedule:
          - {hold: run, seconds: 2}
          - {ramp: walk, seconds: 5}
          - {hold: walk, seconds: 3}
      transitions_stochastic:
        runs: 4
        mode: stochastic
        start: walk
        schedule:
          - {hold: walk, seconds: 3}
          - {hold: run, seconds: 7}
      bifurcation_sweep:
        seconds: 15
        sweep:
          levels: {start: 0.0, stop: 1.0, num: 21}
          starts: [walk, run]

  three_motions:
    clips:
      - name: walk
        asf: subjects/02/02.asf
        amc: subjects/02/02_01.amc
        start: 0
        stop: null
        sha256: 1503c481f4726e640c77888f0c841dd3be0694684bcd32296cf53685c6fc1492
        asf_sha256: c9f5ff45b4437b279f58b95dacf017afd3135373096274df69436a9354d796cf
      # 02_06 repeats "bend over, scoop up, rise" about seven times. The first bend:
      # the pelvis height (root TY) stands at 17.74 (median of frames 0-39), drops
      # more than 0.25 below it at frame 68, bottoms out at 11.17 at frame 145 and is
      # back within 0.25 at frame 239. We keep 60-246, a few frames of standing either side.
      # `python -m tdbn bend-window <cmu_root>/subjects/02/02.asf <cmu_root>/subjects/02/02_06.amc`
      # recomputes these numbers (and lists the other five bends).
      - name: bend
        asf: subjects/02/02.asf
        amc: subjects/02/02_06.amc
        start: 60
        stop: 246
        sha256: 410294c104bf6c4cbcc7f5757e8a24d012beca0090ab96779b7b1611d5a3fdc1
        asf_sha256: c9f5ff45b4437b279f58b95dacf017afd3135373096274df69436a9354d796cf
      - name: run
        asf: subjects/02/02.asf
        amc: subjects/02/02_03.amc
        start: 0
        stop: null
        sha256: 07df256876f0941ea464083162503790a05ffa021fd6d6d5b2c22ac98127762a
        asf_sha256: c9f5ff45b4437b279f58b95dacf017afd3135373096274df69436a9354d796cf
    control:
      scheme: one_hot   # crbm.hidden units in one equal block per motion
      motions: [walk, bend, run]
    # One unit per motion (a weak control, as for walk_run), a six-frame history and a
    # CRBM trained much harder: the bend is a slow non-rhythmic motion the default
    # training leaves as a still pose.
    crbm:
      hidden: 3
      order: 6
      learning_rate: 0.01
      epochs: 600
      cd_k: 5
    # Departs from the thesis's RBM, which has no sparsity penalty: a target of 0.1 for the
    # hidden units' mean activation at cost 0.1 (rbm.sparsity_target, rbm.sparsity_cost), at
    # the thesis's budget of 1000 epochs at 1e-3. Without it the walk held 10 s dies down on
    # 9 of seeds 0-9 (claim walk_held_stays_walk), and every way tried to hold it lost the
    # bend: history noise (study crbm_seeds, its bend_* variants) and a longer-trained RBM
    # (study bend_budget) each keep the walk and lose the bend from most phases. With the
    # sparse RBM the held walk stays a walk on every seed and the bend is kept (study
    # sparsity, seeds 0-9); a weaker or stronger penalty loses bend phases (cost 0.05-0.07:
    # 3-5 of 10 seeds reach the bend from 90% of phases; 0.15-0.3: 0-1).
    # The sparse RBM is trained by CD-5 (rbm.cd_k; the thesis: CD-1): with CD-1 the bend is
    # reached from 90% of the walk's phases on 8 of seeds 0-9 (seeds 6 and 9: 36 and 26 of 48
    # phases), with CD-5 from all 48 on every seed, and every three_motions claim holds on
    # seeds 0-9 (study sparsity, its variant cd1 the CD-1 RBM).
    rbm:
      sparsity_target: 0.1
      sparsity_cost: 0.1
      cd_k: 5
    # The control's onset: a changed control is reached linearly over 0.5 s, from
    # wherever it was, in every scenario and in the player (the thesis switches in one
    # step). After a step the walk state falls, depending on the walk's phase, into the bend
    # clip's first frames or into its upright end (the end of the rise, a fixed point of the
    # bend control); under the onset the walk goes on until part of the bend control and
    # enters the bend at its start. On the thesis's RBM the onset of 1 s shipped before
    # brought seeds meeting every three_motions claim from 2 of seeds 0-4 with the step to 4
    # (study onset, seeds 0-9, whose variants keep that RBM; the step stays runnable as its
    # variant `step` and as study thesis's thesis_bend). On the sparse RBM 0.5 s reaches the
    # bend from at least 90% of phases on 8 of seeds 0-9 and its full depth on 10, against 7
    # and 7 with 1 s and 6 and 8 with 1.5 s (study sparsity).
    generate:
      control_onset_seconds: 0.5
    scenarios:
      # each gait held 10 s from its own clip, as in walk_run: the second halves are
      # measured against the training clips (metrics/summary.csv, group fidelity)
      walk_held:
        start: walk
        schedule:
          - {hold: walk, seconds: 10}
      run_held:
        start: run
        schedule:
          - {hold: run, seconds: 10}
      bend_complete:
        start: walk
        schedule:
          - {hold: walk, seconds: 3}
          - {hold: bend, seconds: 2.5}
          - {hold: run, seconds: 4}
      bend_interrupted_mid:
        start: walk
        schedule:
          - {hold: walk, seconds: 3}
          - {hold: bend, seconds: 0.25}
          - {hold: run, seconds: 4}
      bend_interrupted_early:
        start: walk
        schedule:
          - {hold: walk, seconds: 3}
          - {hold: bend, seconds: 0.1}
          - {hold: run, seconds: 4}
      # the bend entered from every walk phase: run r switches P*r/48 frames after run 0
      # (P the training walk period), so the last segment runs 3 s to 3 s + P
      bend_from_every_phase:
        runs: 48
        start: walk
        phase_steps: {cycle: walk}
        schedule:
          - {hold: walk, seconds: 3}
          - {hold: bend, seconds: 2.5}
          - {hold: run, seconds: 3}
      # the bend control held: the bend has an ending, so a fixed point, not a cycle
      bend_hold:
        start: walk
        schedule:
          - {hold: walk, seconds: 3}
          - {hold: bend, seconds: 6}

# Studies (`snakemake study_<name>`, `snakemake studies`): variants of experiments over
# seeds; each cell is results/studies/<study>/<variant>/seed<N>/<experiment>/ and every
# claim of every cell lands in results/studies/<study>/{claims,summary}.csv and claims.png.
# A variant is a mapping of dotted config keys of the experiment to values; `shipped`
# (no overrides) is always there; the reserved key `experiments` restricts a variant to
# some of the study's experiments. Cells whose settings equal another's reuse its files.
studies:
  robustness:
    experiments: [walk, walk_root, walk_run, three_motions]
    seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  ablations:
    experiments: [walk, walk_run]
    variants:
      dense: {rbm.mask: dense}
      order1: {crbm.order: 1}
      order2: {crbm.order: 2}
      order6: {crbm.order: 6}
      hidden_per_part10: {rbm.hidden_per_part: 10}
      hidden_per_part60: {rbm.hidden_per_part: 60}
      # walk_run's CRBM on the clean past
      clean_history: {experiments: [walk_run], crbm.history_noise: 0.0}
    seeds: [0, 1, 2, 3, 4]
  # The size of walk_run's control layer (`snakemake study_control_units`): the gait
  # parameter's gain; the shipped size is 2, on a noisy history.
  control_units:
    experiments: [walk_run]
    variants:
      units1: {crbm.hidden: 1}
      units5: {crbm.hidden: 5}
      units10: {crbm.hidden: 10}
      units20: {crbm.hidden: 20}
      units50: {crbm.hidden: 50}
      # one unit on the clean past, trained three times longer
      units1_clean_300epochs: {crbm.hidden: 1, crbm.epochs: 300, crbm.history_noise: 0.0}
    seeds: [0, 1, 2, 3, 4]
  # The baselines beside the TDBN, each with the same tuning budget (`snakemake study_baselines`):
  # six settings per model around its published or shipped point, over seeds 0-4. "Best" is
  # the highest mean claims share over walk and walk_run on these same seeds 0-4: the
  # selection and the report use the same seeds. `shipped` is the TDBN's shipped point; the
  # Taylor models' point is the schema's (their papers and code, defaults.visible_crbm above).
  baselines:
    experiments: [walk, walk_run, three_motions]
    variants:
      # the TDBN: its CRBM around the shipped point (the RBM is shared)
      tdbn_order2: {crbm.order: 2}
      tdbn_order4: {crbm.order: 4}
      tdbn_cd3: {crbm.cd_k: 3}
      tdbn_decay2e3: {crbm.weight_decay: 0.002}
      tdbn_decay2e2: {crbm.weight_decay: 0.02}
      # the TDBN with a visible autoregressive term, its penalty (visible_autoregressive.weight_decay,
      # default 0.02) around its point: the fit's closed loop on seed 0's walk has a spectral
      # radius of 1.07 at 2e-4 (its generation diverges), 0.90 at 2e-3, 0.82 at 2e-2, 0.71 at 0.1
      tdbn_ar: {model: tdbn_ar}
      tdbn_ar_ar2e3: {model: tdbn_ar, visible_autoregressive.weight_decay: 0.002}
      tdbn_ar_ar2e1: {model: tdbn_ar, visible_autoregressive.weight_decay: 0.2}
      tdbn_ar_order2: {model: tdbn_ar, crbm.order: 2}
      tdbn_ar_order4: {model: tdbn_ar, crbm.order: 4}
      tdbn_ar_cd3: {model: tdbn_ar, crbm.cd_k: 3}
      # Taylor's CRBM on the angles (no history noise: the authors train on the clean past)
      visible_crbm: {model: visible_crbm}
      visible_crbm_hidden100: {model: visible_crbm, visible_crbm.hidden: 100}
      visible_crbm_hidden200: {model: visible_crbm, visible_crbm.hidden: 200}
      visible_crbm_order4: {model: visible_crbm, visible_crbm.order: 4}
      visible_crbm_ar1e3: {model: visible_crbm, visible_crbm.autoregressive_learning_rate: 0.001}
      visible_crbm_cd10: {model: visible_crbm, visible_crbm.cd_k: 10}
      # their two-layer model
      taylor_2layer: {model: taylor_2layer}
      taylor_2layer_hidden100: {model: taylor_2layer, visible_crbm.hidden: 100, crbm2.hidden: 100}
      taylor_2layer_hidden200: {model: taylor_2layer, visible_crbm.hidden: 200, crbm2.hidden: 200}
      taylor_2layer_order4: {model: taylor_2layer, visible_crbm.order: 4, crbm2.order: 4}
      taylor_2layer_ar1e3: {model: taylor_2layer, visible_crbm.autoregressive_learning_rate: 0.001,
                            crbm2.autoregressive_learning_rate: 0.001}
      taylor_2layer_cd10: {model: taylor_2layer, visible_crbm.cd_k: 10, crbm2.cd_k: 10}
    seeds: [0, 1, 2, 3, 4]
  # The bend's onset (`snakemake study_onset`): three_motions reaches a changed control over
  # a time (generate.control_onset_seconds); `step` is the thesis's abrupt switch, the others
  # a shorter or longer onset (0.5 s shipped). Generation only: every variant runs the shipped
  # cells' models. Seeds 5-9 too: which seeds fail is the model's.
  onset:
    experiments: [three_motions]
    variants:
      step: {generate.control_onset_seconds: 0.0}
      onset_0s5: {generate.control_onset_seconds: 0.5}
      onset_1s5: {generate.control_onset_seconds: 1.5}
      onset_2s: {generate.control_onset_seconds: 2.0}
    seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  # The CRBM's settings over seeds 0-9 (`snakemake study_crbm_seeds`): each variant retrains
  # one experiment's CRBM (or regenerates from it) on the shipped cells' bottom RBMs; the
  # bend_* variants on three_motions' former RBM (no sparsity) and onset (1 s), which they
  # were measured with.
  crbm_seeds:
    experiments: [walk, walk_root, walk_run, three_motions]
    variants:
      walk_root_noise0p4: {experiments: [walk_root], crbm.history_noise: 0.4}
      walk_root_noise0p6_to_0p3: {experiments: [walk_root], crbm.history_noise: 0.6, crbm.history_noise_final: 0.3}
      walk_noise0p5: {experiments: [walk], crbm.history_noise: 0.5}
      walk_noise0p6: {experiments: [walk], crbm.history_noise: 0.6}
      walk_noise0p6_to_0p3: {experiments: [walk], crbm.history_noise: 0.6, crbm.history_noise_final: 0.3}
      walk_decay0p002: {experiments: [walk], crbm.weight_decay: 0.002}
      gait_decay0p002: {experiments: [walk_run], crbm.weight_decay: 0.002}
      gait_noise0p3: {experiments: [walk_run], crbm.history_noise: 0.3}
      gait_noise0p4_to_0p2: {experiments: [walk_run], crbm.history_noise: 0.4, crbm.history_noise_final: 0.2}
      gait_units3: {experiments: [walk_run], crbm.hidden: 3}
      bend_noise0p1: {experiments: [three_motions], rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0, crbm.history_noise: 0.1}
      bend_noise0p3: {experiments: [three_motions], rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0, crbm.history_noise: 0.3}
      bend_noise0p3_to_0: {experiments: [three_motions], rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0, crbm.history_noise: 0.3, crbm.history_noise_final: 0.0}
      bend_noise0p2: {experiments: [three_motions], rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0, crbm.history_noise: 0.2}
      bend_noise0p3_to_0p15: {experiments: [three_motions], rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0, crbm.history_noise: 0.3, crbm.history_noise_final: 0.15}
      bend_noise0p5_to_0: {experiments: [three_motions], rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0, crbm.history_noise: 0.5, crbm.history_noise_final: 0.0}
      bend_onset1p5: {experiments: [three_motions], rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.5}
    seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  # The bottom RBM's training budget over seeds 0-9 (`snakemake study_rbm_seeds`): each variant
  # retrains one experiment's RBM (and the CRBM on its codes) with a neighbour of the shipped
  # budget, or with the thesis's (1000 epochs of 1e-3) and the CRBM shipped with it before.
  rbm_seeds:
    experiments: [walk, walk_root, walk_run]
    variants:
      walk_epochs3000_lr0p003: {experiments: [walk], rbm.epochs: 3000, rbm.learning_rate: 0.003}
      root_epochs3000_lr0p003: {experiments: [walk_root], rbm.epochs: 3000, rbm.learning_rate: 0.003}
      gait_epochs10000_lr0p003: {experiments: [walk_run], rbm.epochs: 10000, rbm.learning_rate: 0.003}
      gait_noise0p3: {experiments: [walk_run], crbm.history_noise: 0.3}
      walk_thesis_budget: {experiments: [walk], rbm.epochs: 1000, rbm.learning_rate: 0.001}
      root_thesis_budget: {experiments: [walk_root], rbm.epochs: 1000, rbm.learning_rate: 0.001}
      gait_thesis_budget_noise0p3: {experiments: [walk_run], rbm.epochs: 1000, rbm.learning_rate: 0.001,
                                    crbm.history_noise: 0.3}
    seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  # The generator in double precision beside the shipped float32 (`snakemake study_precision`):
  # the same models, every frame's products and states in float64.
  precision:
    experiments: [walk, walk_run, three_motions]
    variants:
      float64: {generate.precision: float64}
    seeds: [0, 1, 2, 3, 4]
  # The two trainings in double precision beside the shipped single (`snakemake
  # study_training_precision`): the same random stream, so the models differ by rounding.
  training_precision:
    experiments: [walk, walk_run, three_motions]
    variants:
      float64: {rbm.precision: float64, crbm.precision: float64}
    seeds: [0, 1, 2, 3, 4]
  # The thesis's own settings beside the shipped ones (`snakemake study_thesis`): where the
  # shipped config departs from them (above, per experiment) the claims show the difference.
  thesis:
    experiments: [walk, walk_run, three_motions]
    variants:
      thesis_walk: {experiments: [walk], generate.gibbs_iterations: 10, crbm.history_noise: 0.0,
                    rbm.epochs: 1000, rbm.learning_rate: 0.001, fill_in.observed: raw,
                    fill_in.missing_state: encoded}
      thesis_gait: {experiments: [walk_run], crbm.hidden: 20, crbm.learning_rate: 0.001, crbm.epochs: 100,
                    crbm.history_noise: 0.0, rbm.epochs: 1000, rbm.learning_rate: 0.001}
      thesis_bend: {experiments: [three_motions], rbm.cd_k: 1, rbm.sparsity_cost: 0.0, crbm.hidden: 21, crbm.order: 3, crbm.learning_rate: 0.001,
                    crbm.epochs: 100, crbm.cd_k: 1, generate.control_onset_seconds: 0.0}
    seeds: [0, 1, 2, 3, 4]

  # The bottom RBM (`snakemake study_bottom_rbm`): its Gaussian and its training budget.
  # The visible std (rbm.visible_std): unit variance on z-scored angles (the thesis) against
  # sharper visibles, each at the thesis's budget of 1000 epochs at 1e-3 (set explicitly, so
  # that these variants stay what they measure while walk, walk_root and walk_run ship a
  # longer training): what the round trip keeps of each gait's swing and of the feet, and what
  # the closed loop makes. Sharper visibles also sharpen the hidden codes the CRBM learns:
  # walk_run's two control units no longer switch run -> walk, so its variants retune the
  # CRBM's control size and history noise; the walk's, its history noise.
  # The budget (rbm.epochs, rbm.learning_rate): at 1000 epochs of 1e-3 the RBM is still
  # learning (its round trip improves with more), so longer and faster trainings, at each
  # experiment's own std; the long_training_bend_* variants retune three_motions' CRBM on
  # the longer-trained RBM. Study rbm_seeds takes the chosen budgets over seeds 0-9. The
  # budgets and trainings set for every experiment leave three_motions out: its RBM's are in
  # studies bend_budget and sparsity.
  bottom_rbm:
    experiments: [walk, walk_root, walk_run, three_motions]
    variants:
      thesis_budget: {experiments: [walk, walk_root, walk_run], rbm.epochs: 1000, rbm.learning_rate: 0.001}
      unit_variance: {experiments: [walk_root], rbm.visible_std: 1.0, rbm.epochs: 1000, rbm.learning_rate: 0.001}
      visible_std_0p5: {experiments: [walk, walk_root, walk_run], rbm.visible_std: 0.5, rbm.epochs: 1000,
                        rbm.learning_rate: 0.001}
      visible_std_0p7: {experiments: [walk, walk_root, walk_run], rbm.visible_std: 0.7, rbm.epochs: 1000,
                        rbm.learning_rate: 0.001}
      visible_std_0p5_units10_noise0p4: {experiments: [walk_run], rbm.visible_std: 0.5, crbm.hidden: 10,
                                         crbm.history_noise: 0.4, rbm.epochs: 1000, rbm.learning_rate: 0.001}
      visible_std_0p5_units3: {experiments: [walk_run], rbm.visible_std: 0.5, crbm.hidden: 3, rbm.epochs: 1000,
                               rbm.learning_rate: 0.001}
      visible_std_0p5_units5: {experiments: [walk_run], rbm.visible_std: 0.5, crbm.hidden: 5, rbm.epochs: 1000,
                               rbm.learning_rate: 0.001}
      visible_std_0p5_noise0p5: {experiments: [walk_run], rbm.visible_std: 0.5, crbm.history_noise: 0.5,
                                 rbm.epochs: 1000, rbm.learning_rate: 0.001}
      visible_std_0p5_units10: {experiments: [walk_run], rbm.visible_std: 0.5, crbm.hidden: 10, rbm.epochs: 1000,
                                rbm.learning_rate: 0.001}
      visible_std_0p5_units5_noise0p5: {experiments: [walk_run], rbm.visible_std: 0.5, crbm.hidden: 5,
                                        crbm.history_noise: 0.5, rbm.epochs: 1000, rbm.learning_rate: 0.001}
      visible_std_0p5_units20: {experiments: [walk_run], rbm.visible_std: 0.5, crbm.hidden: 20, rbm.epochs: 1000,
                                rbm.learning_rate: 0.001}
      visible_std_0p5_walk_noise0p5: {experiments: [walk], rbm.visible_std: 0.5, crbm.history_noise: 0.5,
                                      rbm.epochs: 1000, rbm.learning_rate: 0.001}
      visible_std_0p5_walk_noise0p6: {experiments: [walk], rbm.visible_std: 0.5, crbm.history_noise: 0.6,
                                      rbm.epochs: 1000, rbm.learning_rate: 0.001}
      visible_std_0p5_root_noise0p4: {experiments: [walk_root], rbm.visible_std: 0.5, crbm.history_noise: 0.4,
                                      rbm.epochs: 1000, rbm.learning_rate: 0.001}
      rbm_epochs3000: {experiments: [walk, walk_root, walk_run], rbm.epochs: 3000, rbm.learning_rate: 0.001}
      rbm_lr0p003: {experiments: [walk, walk_root, walk_run], rbm.epochs: 1000, rbm.learning_rate: 0.003}
      long_training: {experiments: [walk, walk_root, walk_run], rbm.epochs: 3000, rbm.learning_rate: 0.003}
      rbm_epochs3000_lr0p01: {experiments: [walk, walk_root, walk_run], rbm.epochs: 3000, rbm.learning_rate: 0.01}
      rbm_epochs10000_lr0p003: {experiments: [walk, walk_root, walk_run], rbm.epochs: 10000, rbm.learning_rate: 0.003}
      visible_std_0p5_long_training: {experiments: [walk, walk_run], rbm.visible_std: 0.5, rbm.epochs: 3000,
                                      rbm.learning_rate: 0.003}
      visible_std_0p3_long_training: {experiments: [walk, walk_root, walk_run], rbm.visible_std: 0.3,
                                      rbm.epochs: 3000, rbm.learning_rate: 0.003}
      visible_std_0p5_long_training_units5: {experiments: [walk_run], rbm.visible_std: 0.5, rbm.epochs: 3000,
                                             rbm.learning_rate: 0.003, crbm.hidden: 5}
      long_training_gait_noise0p25: {experiments: [walk_run], rbm.epochs: 3000, rbm.learning_rate: 0.003,
                                     crbm.history_noise: 0.25}
      long_training_gait_noise0p35: {experiments: [walk_run], rbm.epochs: 3000, rbm.learning_rate: 0.003,
                                     crbm.history_noise: 0.35}
      long_training_root_noise0p4: {experiments: [walk_root], rbm.epochs: 3000, rbm.learning_rate: 0.003,
                                    crbm.history_noise: 0.4}
      long_training_bend_crbm_epochs1200: {experiments: [three_motions], rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0, rbm.epochs: 3000, rbm.learning_rate: 0.003,
                                           crbm.epochs: 1200}
      long_training_bend_crbm_lr0p02: {experiments: [three_motions], rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0, rbm.epochs: 3000, rbm.learning_rate: 0.003,
                                       crbm.learning_rate: 0.02}
      long_training_bend_noise0p1: {experiments: [three_motions], rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0, rbm.epochs: 3000, rbm.learning_rate: 0.003,
                                    crbm.history_noise: 0.1}
      # CD-5 instead of CD-1, at each experiment's shipped budget: a gradient nearer the
      # likelihood's, for the round trip's feet and swing and for three_motions' trade. It
      # meets none of those targets and costs walk_root's swing and walk_run's run -> walk
      # (docs/studies.md), so walk_root's and walk_run's RBMs keep CD-1. On three_motions'
      # former RBM it lost the bend; its sparse RBM is trained by CD-5 (see there).
      rbm_cd5: {experiments: [walk_root, walk_run, three_motions], rbm.cd_k: 5}
      # Persistent CD (Tieleman 2008) and a sparsity target (Lee et al. 2008) for the bottom
      # RBM, at each experiment's shipped budget. Neither brings the feet or the run's swing to
      # target (docs/studies.md). PCD learns codes that reconstruct worse (walk_root's round
      # trip 2.6-3.3 degrees RMS against 0.9-1.0), and the closed loop walks damped (walk_root's
      # lowest amplitude 0.41-0.55, its feet slide 3.3-4.6x; at a rate of 1e-3, 0.55-0.69 and
      # 2.8-3.6x).
      # Sparsity damps walk_root too (0.54-0.61) and overshoots the walk's and the run's highest
      # channels (1.66-1.74, 1.32-1.57); at cost 1 the walk_root model dies out. On
      # three_motions a sparsity of 0.1 at cost 0.1 keeps the held walk a walk and the bend,
      # and three_motions ships it (study sparsity, seeds 0-9).
      rbm_pcd: {experiments: [walk, walk_root, walk_run], rbm.persistent: true}
      rbm_pcd_lr0p001: {experiments: [walk_root], rbm.persistent: true, rbm.learning_rate: 0.001}
      rbm_sparse0p1: {experiments: [walk, walk_root, walk_run], rbm.sparsity_target: 0.1, rbm.sparsity_cost: 0.1}
      rbm_sparse1: {experiments: [walk, walk_root, walk_run], rbm.sparsity_target: 0.1, rbm.sparsity_cost: 1.0}
      # Each clip weighed the same (rbm.balance_clips: walk_run's 58-frame run seen twice per
      # epoch beside its 115-frame walk): the run's lowest channel 0.46-0.48 (from 0.43-0.47),
      # its round trip 2.44-2.53 degrees (from 2.51-2.60), every claim kept; the walk's lowest
      # channel 0.67-0.75. Study gait_swing builds on it.
      rbm_balanced: {experiments: [walk_run], rbm.balance_clips: true}
    seeds: [0, 1, 2, 3, 4]

  # More hidden units where the fidelity targets miss (`snakemake study_part_units`): the legs
  # (walk_root's feet; walk's right leg filled in) and the arms (walk_run's run, whose lowest
  # periodic amplitudes are the hands and thumbs), at each experiment's shipped budget, against
  # the thesis's 30 units per part. rbm.hidden_of_part sets the parts it names. Capacity is
  # not what these targets miss: the RBM's round trip slides the feet as far with 60 or 90
  # units per leg, the run's hands swing as little with 60 per arm, and the right leg's
  # fill-in moves by a fraction of a degree (docs/studies.md); the shipped RBM keeps 30.
  part_units:
    experiments: [walk, walk_root, walk_run]
    variants:
      legs60: {experiments: [walk, walk_root], rbm.hidden_of_part: {left_leg: 60, right_leg: 60}}
      legs90: {experiments: [walk, walk_root], rbm.hidden_of_part: {left_leg: 90, right_leg: 90}}
      arms60: {experiments: [walk_run], rbm.hidden_of_part: {left_arm: 60, right_arm: 60}}
      hidden60: {rbm.hidden_per_part: 60}
      # The root's six channels (root: velocity) as a sixth part of their own (parts preset
      # cmu_asf_root) instead of the trunk's: 30 units (hidden_per_part), or 10. With 30 the
      # feet slide a little less (1.97-2.57 against 2.29-2.86; target 1.5) and 2 seeds' perturbed
      # walks stop coming back (80 and 11 of 100); with 10 they slide more (2.71-2.92).
      root_part: {experiments: [walk_root], parts: cmu_asf_root}
      root_part10: {experiments: [walk_root], parts: cmu_asf_root, rbm.hidden_of_part: {root: 10}}
    seeds: [0, 1, 2, 3, 4]

  # three_motions' trade (`snakemake study_bend_budget`): at the thesis's RBM budget the bend
  # is reached and the walk held 10 s dies down; on the longer-trained RBM (bottom_rbm's
  # long_training) the walk holds and the bend stays shallow. Budgets between the two, and on
  # the longer-trained RBM a stepped control, more control units and a longer history. None
  # keeps both: the walk holds on the longer budgets and the bend is then reached from
  # almost no phase (docs/studies.md), so three_motions keeps the thesis's budget. The
  # variants keep the thesis's RBM (no sparsity) and the onset of 1 s they were measured
  # with; `shipped` is the sparse RBM, which keeps both (study sparsity).
  bend_budget:
    experiments: [three_motions]
    variants:
      rbm_epochs1500: {rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0, rbm.epochs: 1500}
      rbm_epochs2000: {rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0, rbm.epochs: 2000}
      long_training_step: {rbm.cd_k: 1, rbm.sparsity_cost: 0.0, rbm.epochs: 3000, rbm.learning_rate: 0.003, generate.control_onset_seconds: 0.0}
      long_training_units6: {rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0, rbm.epochs: 3000, rbm.learning_rate: 0.003, crbm.hidden: 6}
      long_training_units15: {rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0, rbm.epochs: 3000, rbm.learning_rate: 0.003, crbm.hidden: 15}
      long_training_order12: {rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0, rbm.epochs: 3000, rbm.learning_rate: 0.003, crbm.order: 12}
    seeds: [0, 1, 2, 3, 4]

  # A temporal term at the bottom for the root-velocity walk's feet (`snakemake
  # study_temporal_bottom`): model tdbn_ar (the TDBN with the past angles biasing the RBM's
  # visibles, DESIGN.md "Baselines") on walk_root at its ridge penalties of the baselines
  # study. The RBM's round trip slides the feet whatever its capacity or training
  # (part_units, bottom_rbm); the question is whether a visible term that sees the last frames
  # keeps a planted foot planted. It helps a little and not enough: the slide ratio is
  # 2.15-2.45 (tdbn_ar) against the TDBN's 2.29-2.86 and the target's 1.5, the skating share
  # 0.12-0.18 (one seed of the weakest ridge within 0.103); every claim holds as the TDBN's
  # (docs/studies.md).
  temporal_bottom:
    experiments: [walk_root]
    variants:
      tdbn_ar: {model: tdbn_ar}
      tdbn_ar_ar2e3: {model: tdbn_ar, visible_autoregressive.weight_decay: 0.002}
      tdbn_ar_ar2e1: {model: tdbn_ar, visible_autoregressive.weight_decay: 0.2}
    seeds: [0, 1, 2, 3, 4]

  # The walk's CRBM for the fill-in (`snakemake study_fill_crbm`): at the shipped 100 epochs
  # its top layer's weights are about 0.02, so the observed parts of a frame hardly reach a
  # missing leg's units within the frame and the leg is predicted from the past, two frames
  # behind the truth. A longer training, more top units and less history noise strengthen
  # the top layer; the walk's claims say what each costs. None reaches nearest neighbour's
  # 6.46 degrees on the right leg: the best, 50 top units trained 1000 epochs, fills it with
  # 6.97-7.75 (shipped 7.59-8.16), and then 43-67 of 100 perturbed walks come back and the
  # walk swings up to 1.43x its training; 50 units at 100 epochs keep the walk's claims and
  # fill with 7.49-7.95. Less history noise (0.2) fills worse (7.80-8.15) and damps the walk.
  # More history noise does the opposite (as we read it, trained on a past that tells it
  # little, the top layer learns to carry a frame's observed parts to its missing ones): 50 units, 1000
  # epochs at noise 0.8 fill the right leg with 6.15-6.57 and at noise 1.0 with 6.16-6.45
  # (every seed under 6.46); 100 units, 2000 epochs at noise 1.0 fill both parts under nearest
  # neighbour on every seed, in RMS (right leg 6.12-6.41, upper body 5.51-5.67 against 5.97)
  # and in cumulative error. None of these is a walk any more: on no seed is the period within
  # 10% of training's (1.24-2.6 times it, or no period at all), and 2-90 of 100 perturbed walks
  # come back. Ending the noise at 0.4 (history_noise_final) keeps the walk's highest channel
  # but neither its basin nor the fill (6.49-6.96). The shipped CRBM stays the generator's.
  fill_crbm:
    experiments: [walk]
    variants:
      crbm_epochs300: {crbm.epochs: 300}
      crbm_epochs1000: {crbm.epochs: 1000}
      crbm_hidden50: {crbm.hidden: 50}
      crbm_hidden50_epochs1000: {crbm.hidden: 50, crbm.epochs: 1000}
      noise0p2: {crbm.history_noise: 0.2}
      crbm_hidden50_epochs1000_noise0p6: {crbm.hidden: 50, crbm.epochs: 1000, crbm.history_noise: 0.6}
      crbm_hidden50_epochs1000_noise0p8: {crbm.hidden: 50, crbm.epochs: 1000, crbm.history_noise: 0.8}
      crbm_hidden50_epochs300_noise0p5: {crbm.hidden: 50, crbm.epochs: 300, crbm.history_noise: 0.5}
      crbm_hidden50_epochs1000_noise1p0: {crbm.hidden: 50, crbm.epochs: 1000, crbm.history_noise: 1.0}
      crbm_hidden100_epochs1000_noise0p8: {crbm.hidden: 100, crbm.epochs: 1000, crbm.history_noise: 0.8}
      crbm_hidden50_epochs2000_noise0p8: {crbm.hidden: 50, crbm.epochs: 2000, crbm.history_noise: 0.8}
      crbm_hidden50_epochs1000_noise1p0_to_0p4: {crbm.hidden: 50, crbm.epochs: 1000, crbm.history_noise: 1.0,
                                                 crbm.history_noise_final: 0.4}
      crbm_hidden50_epochs2000_noise1p0: {crbm.hidden: 50, crbm.epochs: 2000, crbm.history_noise: 1.0}
      crbm_hidden100_epochs2000_noise1p0: {crbm.hidden: 100, crbm.epochs: 2000, crbm.history_noise: 1.0}
    seeds: [0, 1, 2, 3, 4]

  # A sparsity target for the bottom RBM around study bottom_rbm's rbm_sparse0p1 (`snakemake
  # study_sparsity`), over seeds 0-9: three_motions' held walk and its bend, and walk_run's
  # two gaits' swing, at weaker and stronger penalties and other targets.
  sparsity:
    experiments: [three_motions, walk_run]
    variants:
      # three_motions' former settings: the thesis's RBM, the onset of 1 s
      no_sparsity_onset1s: {experiments: [three_motions], rbm.cd_k: 1, rbm.sparsity_cost: 0.0, generate.control_onset_seconds: 1.0}
      sparse0p1: {experiments: [three_motions], rbm.cd_k: 1, generate.control_onset_seconds: 1.0, rbm.sparsity_target: 0.1, rbm.sparsity_cost: 0.1}
      sparse0p1_cost0p05: {experiments: [three_motions], rbm.cd_k: 1, generate.control_onset_seconds: 1.0, rbm.sparsity_target: 0.1, rbm.sparsity_cost: 0.05}
      sparse0p1_cost0p3: {experiments: [three_motions], rbm.cd_k: 1, generate.control_onset_seconds: 1.0, rbm.sparsity_target: 0.1, rbm.sparsity_cost: 0.3}
      sparse0p05: {experiments: [three_motions], rbm.cd_k: 1, generate.control_onset_seconds: 1.0, rbm.sparsity_target: 0.05, rbm.sparsity_cost: 0.1}
      sparse0p2: {experiments: [three_motions], rbm.cd_k: 1, generate.control_onset_seconds: 1.0, rbm.sparsity_target: 0.2, rbm.sparsity_cost: 0.1}
      sparse0p15: {experiments: [three_motions], rbm.cd_k: 1, generate.control_onset_seconds: 1.0, rbm.sparsity_target: 0.15, rbm.sparsity_cost: 0.1}
      sparse0p1_cost0p07: {experiments: [three_motions], rbm.cd_k: 1, generate.control_onset_seconds: 1.0, rbm.sparsity_target: 0.1, rbm.sparsity_cost: 0.07}
      sparse0p1_cost0p15: {experiments: [three_motions], rbm.cd_k: 1, generate.control_onset_seconds: 1.0, rbm.sparsity_target: 0.1, rbm.sparsity_cost: 0.15}
      sparse0p1_onset1p5: {experiments: [three_motions], rbm.cd_k: 1, rbm.sparsity_target: 0.1, rbm.sparsity_cost: 0.1,
                           generate.control_onset_seconds: 1.5}
      # the sparse RBM trained by CD-1, as the variants above (the shipped one: CD-5)
      cd1: {experiments: [three_motions], rbm.cd_k: 1}
      gait_sparse0p1_cost0p01: {experiments: [walk_run], rbm.sparsity_target: 0.1, rbm.sparsity_cost: 0.01}
      gait_sparse0p1_cost0p03: {experiments: [walk_run], rbm.sparsity_target: 0.1, rbm.sparsity_cost: 0.03}
    seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]

  # walk_run's two gaits' swing (`snakemake study_gait_swing`, seeds 0-4): a sharper bottom
  # RBM, each clip weighed the same (rbm.balance_clips), and the CRBM's control re-tuned for
  # it. On seed 0 the shipped RBM's round trip alone swings the run's channels 0.79 of training
  # at the median and 0.44 at the lowest (lhumerus.rz); at visible std 0.5 it keeps 0.95 at the
  # median, but with the 2 control units the sharper model is bistable at every gait
  # parameter (study bottom_rbm: run -> walk never completes). The control layer is a gain
  # (see walk_run): 10 units switch again. The frontier, seeds 0-4:
  # - std 0.5, 10 units: the walk's swing within [0.8, 1.25] on every seed (0.80-0.90 /
  #   1.16-1.20), transitions in 11-15 frames, hysteresis 0.20-0.25; the run's lowest channel
  #   0.58-0.75. Its run fails on the right hand (rthumb.rz, rhand.rz, rwrist.ry, which swing
  #   2.2-2.4 degrees in training): over the channels that swing 3 degrees or more its lowest
  #   is 0.81-0.85 (results/studies/gait_swing/std0p5_units10/seed*/walk_run/metrics/
  #   periodic_amplitude.csv). Unbalanced, the walk's highest channel overshoots (2/5).
  # - sharper (std 0.4, 0.3): the run's lowest 0.69-0.81, but the walk's highest channel
  #   passes 1.25 and run -> walk takes 24-63 frames, each on 2-4 seeds of 5.
  # - 5 units switch walk -> run in 28-34 frames; 8 units damp the walk (its lowest channel
  #   0.74-0.91), 12 lose the sweep's bistable range on 4 seeds, 15 and 20 on every seed
  #   (hysteresis 0.08-0.14 and 0-0.09). History noise 0.1 damps the walk (0.69-0.77); 0.3
  #   brings the bistable range back on every seed and the walk's highest channel to 1.20-1.26;
  #   0.35 overshoots it (1.25-1.34).
  # The shipped walk_run keeps its unit-variance RBM and 2 units, whose claims all hold 10/10.
  # Over ten seeds (study gait_swing_seeds) std 0.5 with 10 units holds the walk's swing 10/10
  # and every claim but the sweep's bistable range, 8/10, under target 1's 9 of 10: on seeds 0
  # and 5 the 21-level sweep finds no level where both gaits persist (on the others the range
  # is one or two levels, 0.45-0.5), though the ramps' switch levels lie 0.20 apart. At history
  # noise 0.3 the bistable range holds 10/10, run -> walk 9/10 (57 frames on seed 6), the walk's
  # lowest channel 10/10 and its highest 7/10 (1.20-1.35); the run's lowest stays 0.59-0.76.
  gait_swing:
    experiments: [walk_run]
    variants:
      std0p5_units5: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 5}
      std0p5_units5_noise0p1: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 5, crbm.history_noise: 0.1}
      std0p5_units10: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 10}
      std0p5_units10_noise0p1: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 10, crbm.history_noise: 0.1}
      std0p7_balanced: {rbm.visible_std: 0.7, rbm.balance_clips: true}
      std0p7_units5: {rbm.visible_std: 0.7, rbm.balance_clips: true, crbm.hidden: 5}
      std0p5_units10_unbalanced: {rbm.visible_std: 0.5, crbm.hidden: 10}
      std0p4_units10: {rbm.visible_std: 0.4, rbm.balance_clips: true, crbm.hidden: 10}
      std0p3_units10: {rbm.visible_std: 0.3, rbm.balance_clips: true, crbm.hidden: 10}
      std0p5_units20: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 20}
      std0p5_units10_arms60: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 10,
                              rbm.hidden_of_part: {left_arm: 60, right_arm: 60}}
      std0p5_units10_noise0p35: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 10, crbm.history_noise: 0.35}
      std0p5_units10_epochs200: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 10, crbm.epochs: 200}
      std0p5_units15: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 15}
      std0p45_units10: {rbm.visible_std: 0.45, rbm.balance_clips: true, crbm.hidden: 10}
      std0p4_units15: {rbm.visible_std: 0.4, rbm.balance_clips: true, crbm.hidden: 15}
      std0p4_units10_noise0p2: {rbm.visible_std: 0.4, rbm.balance_clips: true, crbm.hidden: 10, crbm.history_noise: 0.2}
      std0p4_units10_noise0p3: {rbm.visible_std: 0.4, rbm.balance_clips: true, crbm.hidden: 10, crbm.history_noise: 0.3}
      std0p5_units10_noise0p3: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 10, crbm.history_noise: 0.3}
      std0p5_units8: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 8}
      std0p5_units12: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 12}
      std0p5_units8_noise0p3: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 8, crbm.history_noise: 0.3}
    seeds: [0, 1, 2, 3, 4]

  # study gait_swing's frontier over ten seeds (`snakemake study_gait_swing_seeds`): std 0.5
  # with 10 units above; std 0.45 loses run -> walk on 3 seeds and the walk's highest channel on
  # 5; std 0.4 at noise 0.3 brings the run's lowest channel to 0.80 on 3 of 10 and loses
  # run -> walk on 5 and the walk's highest channel on 7. Between noise 0.25 (bistable range
  # 8/10) and 0.3 (the walk's highest channel 7/10), noise 0.275 holds the walk's swing 10/10
  # (0.82-0.92 / 1.18-1.24) and every claim on 9/10 or more: seed 5 has no bistable level and
  # seed 6 never completes run -> walk; the run's lowest channel stays 0.59-0.76. Noise 0.3
  # falling to 0.2 damps the walk (4/10) and loses the bistable range on 2; a CRBM weight decay
  # of 0.001 at noise 0.3 holds the bistable range 10/10, run -> walk 9/10 and the walk's
  # highest channel 7/10.
  gait_swing_seeds:
    experiments: [walk_run]
    variants:
      std0p5_units10: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 10}
      std0p45_units10: {rbm.visible_std: 0.45, rbm.balance_clips: true, crbm.hidden: 10}
      std0p4_units10_noise0p3: {rbm.visible_std: 0.4, rbm.balance_clips: true, crbm.hidden: 10, crbm.history_noise: 0.3}
      std0p5_units10_noise0p3: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 10, crbm.history_noise: 0.3}
      std0p5_units10_noise0p275: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 10, crbm.history_noise: 0.275}
      std0p5_units10_noise0p3_to_0p2: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 10, crbm.history_noise: 0.3,
                                       crbm.history_noise_final: 0.2}
      std0p5_units10_noise0p3_decay0p001: {rbm.visible_std: 0.5, rbm.balance_clips: true, crbm.hidden: 10, crbm.history_noise: 0.3,
                                           crbm.weight_decay: 0.001}
    seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
