$schema: "https://json-schema.org/draft/2020-12/schema"
title: tdbn configuration
description: >
  The experiments of the thesis, their CMU clips, hyperparameters and generation
  scenarios. Unknown keys are rejected so that a typo cannot pass silently.
type: object
additionalProperties: false
required: [cmu_root, seed, fps, experiments]

$defs:
  rbm:
    type: object
    additionalProperties: false
    properties:
      hidden_per_part: {type: integer, minimum: 1}
      hidden_of_part:
        type: object
        description: "hidden units of the parts it names, the others keeping hidden_per_part (absent: every part hidden_per_part, the thesis)"
        propertyNames: {enum: [left_leg, right_leg, left_arm, right_arm, trunk, root]}
        additionalProperties: {type: integer, minimum: 1}
      mask: {enum: [block, dense], default: block, description: "block: each part's angles see only its hidden units (the thesis); dense: fully connected"}
      learning_rate: {type: number, exclusiveMinimum: 0}
      momentum: {type: number, minimum: 0, maximum: 1}
      weight_decay: {type: number, minimum: 0}
      batch_size: {type: integer, minimum: 1}
      epochs: {type: integer, minimum: 1}
      cd_k: {type: integer, minimum: 1}
      persistent: {type: boolean, default: false, description: "persistent CD (Tieleman 2008): the negative phase carries on fantasy chains instead of starting at the data (false: CD-k from the data, the thesis)"}
      sparsity_target: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.1, description: "the hidden units' mean activation the sparsity penalty pulls to (only with sparsity_cost)"}
      sparsity_cost: {type: number, minimum: 0, default: 0.0, description: "weight of the sparsity penalty on the hidden biases (0: none, the thesis)"}
      balance_clips: {type: boolean, default: false, description: "train the RBM on every clip's frames repeated to the longest clip's count, so that each clip weighs the same (false: every frame once, the thesis)"}
      visible_std: {type: number, exclusiveMinimum: 0, default: 1.0, description: "std of the RBM's Gaussian visibles on the normalised angles (1: unit variance, the thesis); smaller makes the hidden units explain more of each frame (rbm.h5 stores it as visible_std)"}
      precision: {enum: [float64, float32], default: float64, description: "floating point of the RBM's training; the stored model is float64 either way"}
  crbm:
    type: object
    additionalProperties: false
    properties:
      order: {type: integer, minimum: 1}
      hidden: {type: integer, minimum: 1, description: "size of the 2nd hidden layer (K2)"}
      learning_rate: {type: number, exclusiveMinimum: 0}
      momentum: {type: number, minimum: 0, maximum: 1}
      weight_decay: {type: number, minimum: 0}
      batch_size: {type: integer, minimum: 1}
      epochs: {type: integer, minimum: 1}
      cd_k: {type: integer, minimum: 1}
      history_noise: {type: number, minimum: 0, default: 0.0, description: "std of Gaussian noise added to the past states during CRBM training only (0: none)"}
      history_noise_final: {type: [number, "null"], minimum: 0, default: null, description: "the history noise's std at the last training epoch, reached linearly from history_noise at the first (null: history_noise throughout)"}
      precision: {enum: [float64, float32], default: float64, description: "floating point of the CRBM's training, the visible-CRBM baseline's too; the stored model is float64 either way"}
  taylor_crbm:
    type: object
    additionalProperties: false
    description: "a Taylor CRBM layer of a baseline (visible_crbm: on the angles; crbm2: the two-layer model's second, on the first's hidden units); every key has its default"
    properties:
      hidden: {type: integer, minimum: 1, default: 150, description: "hidden units (never the control: the control is an input that biases them)"}
      order: {type: integer, minimum: 1, default: 3, description: "past frames (visible_crbm) or past first-layer states (crbm2)"}
      learning_rate: {type: number, exclusiveMinimum: 0, default: 0.001, description: "of the weights, the past-to-hidden and control-to-hidden weights and the biases"}
      autoregressive_learning_rate: {type: number, exclusiveMinimum: 0, default: 0.0001, description: "of the autoregressive weights"}
      momentum: {type: number, minimum: 0, maximum: 1, default: 0.9}
      weight_decay: {type: number, minimum: 0, default: 0.0002}
      batch_size: {type: integer, minimum: 1, default: 100}
      epochs: {type: integer, minimum: 1, default: 200}
      cd_k: {type: integer, minimum: 1, default: 1}
      gibbs_iterations: {type: integer, minimum: 1, default: 30, description: "alternations per generated frame (binary hidden samples, then a mean-field pass)"}
      precision: {enum: [float64, float32], default: float64, description: "floating point of the training; the stored model is float64 either way"}
  visible_autoregressive:
    type: object
    additionalProperties: false
    description: "the visible autoregressive term of model tdbn_ar (the past angles to the RBM's visible bias); every key has its default"
    properties:
      weight_decay: {type: number, exclusiveMinimum: 0, default: 0.02, description: "the ridge penalty of its fit (the decay of CD's update with the RBM held fixed)"}
  generate:
    type: object
    additionalProperties: false
    properties:
      mode: {enum: [mean_field, stochastic]}
      gibbs_iterations: {type: integer, minimum: 1}
      control_onset_seconds: {type: number, minimum: 0, default: 0.0, description: "a changed control is reached linearly over this long (scenarios and player; 0: a step)"}
      precision: {enum: [float64, float32], default: float64, description: "floating point of the generator's products and states (scenarios and player)"}
  clip:
    type: object
    additionalProperties: false
    required: [name, start, stop, sha256]
    # a clip is an ASF/AMC pair under cmu_root, or one BVH file
    oneOf:
      - required: [asf, amc]
        not: {anyOf: [{required: [bvh]}, {required: [provenance]}]}
      - required: [bvh]
        not: {anyOf: [{required: [asf]}, {required: [amc]}, {required: [asf_sha256]}]}
    properties:
      name: {type: string, pattern: "^[A-Za-z][A-Za-z0-9_]*$"}
      asf: {type: string, description: "path under cmu_root, e.g. subjects/02/02.asf"}
      amc: {type: string, description: "path under cmu_root, e.g. subjects/02/02_01.amc"}
      bvh: {type: string, description: "instead of asf and amc: a BVH file, from the project folder or absolute; its frame time sets its rate"}
      provenance: {type: string, description: "with bvh: a JSON file of what wrote the BVH file (its rule writes it), recorded in data.h5"}
      start: {type: integer, minimum: 0, description: "first frame (0-based, at the file's rate: 120 fps for CMU's AMC)"}
      stop: {type: [integer, "null"], minimum: 1, description: "one past the last frame; null: to the end"}
      sha256: {type: string, pattern: "^[0-9a-f]{64}$", description: "SHA-256 of the AMC (or BVH) file"}
      asf_sha256: {type: string, pattern: "^[0-9a-f]{64}$", description: "SHA-256 of the ASF file"}
  joint_names:
    type: array
    items: {type: string, pattern: "^[^.\\s]+$"}
  segment:
    type: object
    additionalProperties: false
    required: [seconds]
    properties:
      hold: {type: string, description: "motion (clip name) whose control is held"}
      ramp: {type: string, description: "motion whose control is approached linearly"}
      level: {type: number, description: "an explicit gait parameter g to hold"}
      seconds: {type: number, exclusiveMinimum: 0}
  scenario:
    type: object
    additionalProperties: false
    properties:
      runs: {type: integer, minimum: 1, default: 1}
      seconds: {type: number, exclusiveMinimum: 0}
      mode: {enum: [mean_field, stochastic], description: "absent: the experiment's generate.mode"}
      start: {type: string, description: "clip whose first frames set the past hidden states (absent: the first clip)"}
      start_frame: {type: integer, minimum: 0, default: 0}
      initial_noise: {type: number, minimum: 0, default: 0.0, description: "std of Gaussian noise on the initial past hidden states"}
      schedule:
        type: array
        minItems: 1
        items: {$ref: "#/$defs/segment"}
      replay:
        type: object
        additionalProperties: false
        required: [part, from_frame, delay_cycles]
        properties:
          part: {enum: [left_leg, right_leg, left_arm, right_arm, trunk]}
          from_frame: {type: integer, minimum: 0}
          delay_cycles: {type: number}
      phase_steps:
        type: object
        additionalProperties: false
        required: [cycle]
        description: "the runs switch out of the first segment at phases stepping through one cycle of this clip"
        properties:
          cycle: {type: string}
      sweep:
        type: object
        additionalProperties: false
        required: [levels, starts]
        properties:
          levels:
            type: object
            additionalProperties: false
            required: [start, stop, num]
            properties:
              start: {type: number}
              stop: {type: number}
              num: {type: integer, minimum: 2}
          starts:
            type: array
            minItems: 1
            items: {type: string}
  control:
    type: object
    additionalProperties: false
    required: [scheme]
    properties:
      scheme: {enum: [none, gait, one_hot]}
      levels:
        type: object
        description: "gait: the value of g clamped for each clip"
        additionalProperties: {type: number}
      motions:
        type: array
        description: "one_hot: one equal block of units per motion, in this order"
        items: {type: string}
        minItems: 1
  fill_in:
    type: object
    additionalProperties: false
    required: [asf, amc, sha256, from_frame, parts, methods]
    description: "a motion of the training skeleton with parts missing, filled in by each method"
    properties:
      asf: {type: string}
      amc: {type: string}
      sha256: {type: string, pattern: "^[0-9a-f]{64}$"}
      asf_sha256: {type: string, pattern: "^[0-9a-f]{64}$"}
      from_frame: {type: integer, minimum: 1, description: "first missing frame, at the model rate"}
      parts:
        type: array
        minItems: 1
        description: "right_leg, left_leg, upper_body or a comma list of channels"
        items: {type: string, pattern: "^[A-Za-z0-9_.,]+$"}
      methods:
        type: array
        minItems: 1
        items: {enum: [tdbn, nearest, scaled_nearest]}
      iterations: {type: integer, minimum: 1, default: 5, description: "tdbn: alternations per frame"}
      mode: {enum: [mean_field, gibbs], default: mean_field}
      chains: {type: integer, minimum: 1, default: 1, description: "tdbn, mode gibbs: chains averaged"}
      observed: {enum: [raw, clipped], default: raw, description: "tdbn: the observed channels as given (the thesis), or each z-score clipped to its training range"}
      missing_state: {enum: [encoded, predicted], default: encoded, description: "tdbn: a fully missing part's hidden units from the up-pass of its decoded prediction (the thesis's recursion), or the CRBM's prediction itself"}
  experiment:
    type: object
    additionalProperties: false
    required: [clips, control]
    properties:
      clips:
        type: array
        minItems: 1
        items: {$ref: "#/$defs/clip"}
      control: {$ref: "#/$defs/control"}
      rbm: {$ref: "#/$defs/rbm"}
      crbm: {$ref: "#/$defs/crbm"}
      generate: {$ref: "#/$defs/generate"}
      seed: {type: integer, description: "overrides the global seed for this experiment"}
      model: {enum: [tdbn, visible_crbm, taylor_2layer, tdbn_ar], default: tdbn, description: "tdbn: RBM + CRBM over its hidden states; the baselines: visible_crbm (Taylor's CRBM on the angles), taylor_2layer (a second CRBM on its hidden units), tdbn_ar (the TDBN with autoregressive weights from the past angles to the RBM's visible bias)"}
      visible_crbm: {$ref: "#/$defs/taylor_crbm"}
      crbm2: {$ref: "#/$defs/taylor_crbm"}
      visible_autoregressive: {$ref: "#/$defs/visible_autoregressive"}
      parts:
        description: "which joint is in which body part: a preset (cmu_asf: CMU's ASF bone names, the root's channels the trunk's; cmu_asf_root: the same with the root's channels a sixth part, root; cmu_bvh: the common CMU-BVH names, LeftUpLeg ...) or part -> joint names; absent: cmu_asf"
        oneOf:
          - enum: [cmu_asf, cmu_asf_root, cmu_bvh]
          - type: object
            additionalProperties: false
            required: [left_leg, right_leg, left_arm, right_arm, trunk]
            properties:
              left_leg: {$ref: "#/$defs/joint_names"}
              right_leg: {$ref: "#/$defs/joint_names"}
              left_arm: {$ref: "#/$defs/joint_names"}
              right_arm: {$ref: "#/$defs/joint_names"}
              trunk: {$ref: "#/$defs/joint_names"}
              root: {$ref: "#/$defs/joint_names"}
      root:
        enum: [none, velocity]
        default: none
        description: "none (the thesis): the feet put on the ground; velocity: the model also learns the root's motion"
      scenarios:
        type: object
        additionalProperties: {$ref: "#/$defs/scenario"}
      fill_in: {$ref: "#/$defs/fill_in"}

  study:
    type: object
    additionalProperties: false
    properties:
      experiments:
        type: array
        minItems: 1
        items: {type: string}
      variants:
        type: object
        description: "name -> overrides keyed by dotted paths of the experiment section (checked at DAG start)"
        propertyNames: {pattern: "^[A-Za-z][A-Za-z0-9_]*$"}
        additionalProperties: {type: [object, "null"]}
      seeds:
        type: array
        items: {type: integer, minimum: 0}

properties:
  cmu_root: {type: string}
  cmu_url: {type: string, default: "http://mocap.cs.cmu.edu"}
  seed: {type: integer, minimum: 0}
  fps: {type: number, exclusiveMinimum: 0}
  defaults:
    type: object
    additionalProperties: false
    properties:
      rbm: {$ref: "#/$defs/rbm"}
      crbm: {$ref: "#/$defs/crbm"}
      generate: {$ref: "#/$defs/generate"}
      visible_crbm: {$ref: "#/$defs/taylor_crbm"}
      crbm2: {$ref: "#/$defs/taylor_crbm"}
      visible_autoregressive: {$ref: "#/$defs/visible_autoregressive"}
  experiments:
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[A-Za-z][A-Za-z0-9_]*$"}
    additionalProperties: {$ref: "#/$defs/experiment"}
  studies:
    type: object
    propertyNames: {pattern: "^[A-Za-z][A-Za-z0-9_]*$"}
    additionalProperties: {$ref: "#/$defs/study"}

