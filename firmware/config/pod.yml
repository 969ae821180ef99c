%YAML:1.0
# dub4 pod configuration, written from the parameter table (firmware/config/param_table.cpp):
# every parameter with its meaning and allowed values. A key left out keeps its default; an
# unknown key is refused; validate_pod_config checks the values against each other.
---
pod:
  # camera frames per second the frame loop runs at (frame deadline = 1 / rate; 0: as fast as frames come, 1/16 s). 0 or [1, 1000]
  rate_hz: 16
  # status frames per second on CAN. (0, 1000]
  status_rate_hz: 10
  # frame periods without a frame before the camera counts as lost. [1, 1000]
  sensor_timeout_periods: 3
  # bundle node where the pod starts; -1: found by place recognition (node 0 when the map has no vocabulary). [-1, 2147483647]
  start_node: -1
  # camera source: log:DIR; empty: not set
  camera: ""
  # CAN output: socketcan:IFACE, candump:FILE or none
  can: "none"
  # lock all pages after init so no frame waits on a page fault. true|false
  mlockall: true
  # kept free at the end of the frame period for CAN output, milliseconds. [0, 1000]
  publish_margin_ms: 2
  # frame clock: wall (a vehicle) or virtual (modelled costs against the same budget: deterministic replay). wall|virtual
  clock: wall
  # capacity: the last poses kept in memory, and the queue in front of the pose log file. [1, 16777216]
  pose_records: 4096
  # frame latency histogram: bin width (median and p99 are exact to it), microseconds. [1, 1000000]
  latency_bin_us: 50
  # frame latency histogram: range; longer frames count in its last bin (the maximum is exact), milliseconds. [1, 3600000]
  latency_range_ms: 1000
  # what init may reserve for the capacities (map cache, localiser, VO, cues, patches, journal, records: pod_memory_budget), MiB; a configuration that needs more is refused before anything is allocated. [1, 1048576]
  memory_ceiling_mb: 512

vo:
  # capacity: FAST corners kept before bucketing. [1, 1048576]
  max_raw_corners: 8000
  # capacity: features per frame after bucketing. [1, 65536]
  max_features: 1500
  fast:
    # FAST-9 intensity threshold, grey levels. [1, 254]
    threshold: 20
    # pixels at the image edge not tested for corners. [3, 256]
    border: 16
    # 3x3 non-maximum suppression of FAST scores. true|false
    nonmax: true
    # FAST threshold follows the image's contrast (fog, dusk, night). true|false
    adaptive: true
    # adaptive FAST: the lowest threshold (above sensor noise's own corners). [1, 254]
    min_threshold: 5
    # adaptive FAST: the threshold follows the score of this strongest corner. [1, 1048576]
    reference_rank: 50
    # adaptive FAST: threshold = this x that corner's score, within [min_threshold, threshold]. [0, 1]
    reference_ratio: 0.2
  buckets:
    # bucketing grid columns. [1, 1024]
    cols: 12
    # bucketing grid rows. [1, 1024]
    rows: 8
    # strongest corners kept per grid cell. [1, 65536]
    per_cell: 14
  brief_blur:
    # smoothing kernel before BRIEF. box|binomial
    kernel: binomial
    # smoothing radius before BRIEF, pixels (0: none). [0, 4]
    radius: 2
  # search window around the motion prior's prediction, pixels. (0, 1000]
  window_px: 20
  # search window when the prior failed, pixels. (0, 1000]
  wide_window_px: 90
  # largest BRIEF distance of a frame-to-frame match. [0, 256]
  max_hamming: 70
  # ratio test: best < ratio * second best. (0, 1]
  ratio: 0.85
  # refine live observations against the previous patch. true|false
  subpixel: true
  # final solve also uses the right image's observations. true|false
  stereo_refinement: true
  # refine motion and points together over both stereo frames. true|false
  two_view_ba: true
  # Lucas-Kanade sub-pixel alignment of stereo and temporal matches. true|false
  lk_alignment: true
  two_view:
    # two-view bundle adjustment: Gauss-Newton iterations. [1, 100]
    iterations: 6
    # two-view bundle adjustment: observation noise, pixels. (0, 100]
    sigma_px: 1
    # two-view bundle adjustment: Huber threshold, pixels. (0, 100]
    huber_k_px: 1.5
    # two-view bundle adjustment: inlier threshold, pixels. (0, 100]
    inlier_threshold_px: 3
  align:
    # Lucas-Kanade window half size: (2 half + 1)^2 pixels. [1, 7]
    half: 4
    # Lucas-Kanade iterations. [1, 100]
    iterations: 6
    # Lucas-Kanade: further from the start means it slid off the feature. (0, 100]
    max_shift_px: 1.5
    # Lucas-Kanade: mean squared gradient below which a patch is flat. [0, 1000000]
    min_gradient: 0.1
  stereo:
    # stereo search: smallest disparity, pixels. [0, 4096]
    min_disparity: 1
    # stereo search: largest disparity, pixels. [1, 4096]
    max_disparity: 128
    # stereo search: rows tried either side (imperfect rectification). [0, 4]
    row_search: 0
    # stereo: another row wins only if its SAD is this much lower. [0, 1]
    off_row_gain: 0.3
    # stereo: largest mean SAD per pixel, grey levels. [0, 255]
    max_mean_sad: 24
    # stereo: best SAD < uniqueness * second best. (0, 1]
    uniqueness: 0.85
    # stereo: left-right consistency tolerance, pixels. [0, 100]
    lr_tolerance_px: 1
    # stereo: left and right patch halves must agree (depth edges fail). [0, 255]
    max_half_disagreement: 1
    # stereo: pixel noise for the landmark covariance. (0, 100]
    sigma_px: 0.5
    # stereo: disparity noise for the landmark covariance. (0, 100]
    sigma_disparity_px: 0.3
  ransac:
    # VO RANSAC: inlier reprojection threshold, pixels. (0, 100]
    inlier_threshold_px: 2
    # VO RANSAC: probability of drawing one all-inlier sample. (0, 1]
    confidence: 0.999
    # VO RANSAC: most samples drawn. [1, 1000000]
    max_iterations: 300
    # VO RANSAC: fewer inliers and the model is refused. [3, 65536]
    min_inliers: 8
  solver:
    # VO pose solve: Gauss-Newton iterations. [1, 1000]
    max_iterations: 15
    # VO pose solve: Huber threshold, pixels (VO tracks BRIEF on the grayscale image). (0, 100]
    huber_k_px: 1.5
    # VO pose solve: measurement noise, pixels. (0, 100]
    sigma_px: 1
    # VO pose solve: converged below this step (metres, radians). (0, 1]
    step_tolerance: 1e-06
    # VO pose solve: inlier threshold for counts and RMS, pixels. (0, 100]
    inlier_threshold_px: 3
    # VO pose solve: fewer associations and it is not tried. [3, 65536]
    min_associations: 6
  # VO: fewer inliers and the frame's motion is refused. [1, 65536]
  min_inliers: 15
  # distance between map nodes, metres. (0, 1000]
  node_spacing_m: 1
  # new keyframe after this distance, metres. [0, 1000]
  keyframe_distance_m: 0.8
  # new keyframe after this rotation, degrees. [0, 180]
  keyframe_angle_deg: 3
  # new keyframe when inliers fall below this share of the first match. [0, 1]
  keyframe_min_inlier_ratio: 0.6

cues:
  brief_gray:
    # point cue brief-gray (BRIEF on the grayscale image) on. true|false
    enabled: true
    # capacity: brief-gray features per frame, and per map node (at most vo.max_features: they are VO's). [0, 65536]
    capacity: 1500
  brief_inv:
    # point cue brief-inv (BRIEF on the invariant image) on (a monochrome camera turns it off). true|false
    enabled: true
    # capacity: brief-inv features per frame, and per map node. [0, 65536]
    capacity: 600
    # brief-inv: highest FAST threshold on the invariant image (lowered by contrast as VO's, vo.fast.*). [1, 254]
    fast_threshold: 20
    # brief-inv: corners kept per cell of the 12 x 8 grid. [1, 65536]
    per_cell: 6
  surf_gray:
    # point cue surf-gray (SURF on the grayscale image) on. true|false
    enabled: true
    # capacity: surf-gray features per frame, and per map node. [0, 65536]
    capacity: 300
  surf_inv:
    # point cue surf-inv (SURF on the invariant image) on (a monochrome camera turns it off). true|false
    enabled: true
    # capacity: surf-inv features per frame, and per map node. [0, 65536]
    capacity: 300
  surf:
    # SURF: sampling step of the first octave, pixels. [1, 2]
    init_sample: 2
  patch:
    # patch cue: run the map's place-dependent patch detectors (when the map has them). true|false
    enabled: true
    # patch cue: ACF gradient channels = gain x 255 x normalised magnitude (maps are mined with it). (0, 1000]
    magnitude_gain: 0.4
  # stereo points further from the vehicle have no depth: a map node does not keep them, metres. (0, 1000]
  max_landmark_range_m: 60
  # 8-bit invariant image = 128 + gain * F (eq. 2.45). (0, 1000]
  invariant_gain: 64

localiser:
  # capacity: graph indices below this (path memory, recent attempts). [1, 67108864]
  max_nodes: 131072
  # capacity: candidate nodes per frame |Y|. [1, 65536]
  max_candidates: 512
  # capacity: attempts per frame, at least N_p * N_r. [1, 4096]
  max_attempts: 16
  # capacity: node matchers, at least one per pool thread. [1, 64]
  max_workers: 4
  # capacity: live features per attempt. [1, 65536]
  max_live: 2700
  # capacity: map landmarks per attempt. [1, 65536]
  max_landmarks: 2700
  # capacity: patch detectors one attempt runs (the most of a place's bank). [1, 65536]
  max_patches: 128
  # capacity: path memory edges, loaded and recorded. [1, 67108864]
  max_path_edges: 262144
  # capacity: paths in path memory. [1, 1048576]
  max_paths: 1024
  # r of the breadth-first search for candidate nodes, metres. (0, 1000]
  search_radius_m: 12
  # candidate ranking: path (path memory) or distance. distance|path
  policy: path
  # iterations remembered for ranking (T of thesis 5.5.3). [1, 1000]
  window_T: 20
  place:
    # place recognition (FAB-MAP) with no start node, or once lost, when the map has a vocabulary. true|false
    enabled: true
    # place recognition: recognised places verified per frame (at most N_p x N_r attempts in all). [0, 1024]
    top_k: 4
    # place recognition: inliers a fix with no prior needs (check iii; check iv has nothing to agree with). [3, 65536]
    min_inliers: 40
    # place recognition: a place's FAB-MAP posterior must reach this to be verified. [0, 1]
    min_probability: 0
    # capacity: words of the largest vocabulary a map may carry. [1, 16777216]
    max_vocabulary_words: 65536
    # capacity: words of one place-recognition query. [1, 65536]
    max_query_words: 4096
    # FAB-MAP detector model: p(word seen | it is there). (0, 1]
    p_detect: 0.39
    # FAB-MAP detector model: p(word seen | it is not there). [0, 1]
    p_false: 0.005
    # FAB-MAP: prior probability that a query is of a place not in the map. [0, 1]
    p_new_place: 0.1
  match:
    # node match: window around a landmark's predicted position, pixels. (0, 1000]
    window_px: 40
    brief_gray:
      # node match: largest brief-gray descriptor distance, Hamming bits. [0, 256]
      max_distance: 64
      # node match: brief-gray best < ratio * second best distance. (0, 1]
      ratio: 0.85
    brief_inv:
      # node match: largest brief-inv descriptor distance, Hamming bits. [0, 256]
      max_distance: 64
      # node match: brief-inv best < ratio * second best distance. (0, 1]
      ratio: 0.85
    surf_gray:
      # node match: largest surf-gray descriptor distance, squared L2 of the int8 descriptors (unit vectors x 127). [0, 262144]
      max_distance: 4000
      # node match: surf-gray best < ratio * second best distance. (0, 1]
      ratio: 0.72
    surf_inv:
      # node match: largest surf-inv descriptor distance, squared L2 of the int8 descriptors (unit vectors x 127). [0, 262144]
      max_distance: 4000
      # node match: surf-inv best < ratio * second best distance. (0, 1]
      ratio: 0.72
    # node match: fewer inliers fail (check iii). [3, 65536]
    min_inliers: 25
    # node match: larger inlier RMS fails (check ii), pixels. (0, 100]
    max_inlier_rms_px: 1.5
    # node match: landmarks further from the camera are not tried, metres. (0, 10000]
    max_range_m: 60
    # node match: check iii counts point inliers / min_inliers + patch inliers / this. [1, 65536]
    min_patch_inliers: 10
    patch:
      # patch cue: lowest detection score that becomes an association. [-100, 100]
      threshold: -1
      # patch cue: a detection must score this far above the lowest score of its window (a flat response is none). [0, 100]
      min_peak: 0.5
      # patch cue: search radius in 1-sigma of the prior's projected uncertainty. (0, 1000]
      window_sigmas: 3
      # patch cue: smallest search radius, ACF cells of 4 pixels (VO's covariance holds no drift). [0, 64]
      min_window_cells: 6
      # patch cue: largest search radius, ACF cells (the miner's aliasing window). [0, 64]
      max_window_cells: 8
      # patch cue: with this many patch associations RANSAC samples them first. [1, 65536]
      sample_first: 6
    ransac:
      # node match RANSAC: inlier reprojection threshold, pixels. (0, 100]
      inlier_threshold_px: 2
      # node match RANSAC: probability of drawing one all-inlier sample. (0, 1]
      confidence: 0.999
      # node match RANSAC: most samples drawn. [1, 1000000]
      max_iterations: 200
      # node match RANSAC: fewer inliers and the model is refused. [3, 65536]
      min_inliers: 12
    solver:
      # node match pose solve: Gauss-Newton iterations. [1, 1000]
      max_iterations: 15
      huber_k_px:
        # joint pose solve: Huber threshold of brief-gray (BRIEF on the grayscale image), pixels. (0, 100]
        brief_gray: 1.5
        # joint pose solve: Huber threshold of brief-inv (BRIEF on the invariant image), pixels. (0, 100]
        brief_inv: 1.5
        # joint pose solve: Huber threshold of surf-gray (SURF on the grayscale image), pixels. (0, 100]
        surf_gray: 2
        # joint pose solve: Huber threshold of surf-inv (SURF on the invariant image), pixels. (0, 100]
        surf_inv: 2
        # joint pose solve: Huber threshold of patch (patch detectors), pixels. (0, 100]
        patch: 3
      sigma_px:
        # joint pose solve: measurement noise of brief-gray, pixels (its weight is 1 / sigma^2). (0, 100]
        brief_gray: 1
        # joint pose solve: measurement noise of brief-inv, pixels (its weight is 1 / sigma^2). (0, 100]
        brief_inv: 1.2
        # joint pose solve: measurement noise of surf-gray, pixels (its weight is 1 / sigma^2). (0, 100]
        surf_gray: 1.5
        # joint pose solve: measurement noise of surf-inv, pixels (its weight is 1 / sigma^2). (0, 100]
        surf_inv: 1.5
        # joint pose solve: measurement noise of patch, pixels (its weight is 1 / sigma^2). (0, 100]
        patch: 4
      # node match pose solve: converged below this step (metres, radians). (0, 1]
      step_tolerance: 1e-06
      # node match pose solve: inlier threshold for counts and RMS, pixels. (0, 100]
      inlier_threshold_px: 3
      # node match pose solve: fewer associations and it is not tried. [3, 65536]
      min_associations: 6
      tolerance_scale:
        # joint pose solve: a patch's inlier threshold and RMS share, in multiples of a corner's. (0, 1000]
        patch: 4
  # check iv: allowed disagreement with VO, metres (plus per metre open loop). (0, 100]
  vo_agreement_m: 0.5
  # check iv: allowed disagreement with VO, degrees. (0, 180]
  vo_agreement_deg: 3
  # check iv: extra allowed disagreement per metre of open loop, metres. [0, 10]
  vo_agreement_per_m: 0.05
  # open loop this long reports LOST (the search continues), metres. (0, 100000]
  lost_after_m: 40

pipeline:
  # VO failed: per-frame uncertainty added to the last motion, as a share of it (1 sigma). [0, 10]
  coast_sigma_fraction: 0.2
  # VO failed: per-frame uncertainty floor of the constant-velocity motion, metres (1 sigma). [0, 100]
  coast_sigma_m: 0.02
  # VO failed: per-frame rotation uncertainty floor of the constant-velocity motion, degrees (1 sigma). [0, 180]
  coast_sigma_deg: 0.2
  # VO failing this long makes the pose a guess: LOST, and only place recognition can find the pod again, seconds (0: never). [0, 1000]
  lost_after_blind_s: 1
  # extract the invariant cues on a thread of their own while VO runs (same output, less latency). true|false
  cue_thread: true
  # camera frames that cannot be read (truncated, empty, garbage, wrong size) are skipped and coasted over; this many in a row stop the pod with an error (0: never). [0, 1000000]
  max_consecutive_bad_frames: 32

map:
  # pod map bundle file; empty: not set
  path: ""
  # capacity: map nodes held in memory at once. [1, 1048576]
  cache_nodes: 512
  # capacity: landmarks per cached node; a bundle with larger nodes is refused. [1, 65536]
  max_landmarks_per_node: 2700
  # capacity: nodes one prefetch region may hold. [1, 1048576]
  max_region_nodes: 4096
  # capacity: places whose patch detectors are held in memory at once. [1, 65536]
  cache_patch_banks: 64
  # capacity: patch detectors per cached place; a bundle with larger places is refused. [1, 65536]
  max_patches_per_place: 128
  # nodes within this distance of the robot are loaded, metres. (0, 1000]
  prefetch_radius_m: 17

pool:
  # N_p: localisation worker threads (1: inline on the frame thread). [1, 64]
  threads: 2
  # N_r: most rounds of attempts per frame. [1, 1000]
  max_rounds: 2
  # attempts per round, at most N_p (0: one per thread). [0, 64]
  max_jobs_per_round: 0
  # predicted length of the first round, microseconds. [0, 10000000]
  first_round_estimate_us: 10000
  # pin worker k to CPU first_cpu + k (a failure is counted, not fatal). true|false
  pin_cpus: false
  # CPU of worker 0 when pinning. [0, 1023]
  first_cpu: 0

journal:
  # on-board journal of new experiences; empty: none
  path: ""
  # capacity: ended experiences waiting for the writer (one more can be recording). [1, 1024]
  max_pending_experiences: 4
  # capacity: nodes per recorded experience. [1, 1048576]
  max_nodes_per_experience: 256
  # capacity: landmarks per recorded node. [1, 65536]
  max_landmarks_per_node: 2700
  # capacity: one experience slot's landmark arena. [1, 67108864]
  max_landmarks_per_experience: 256000
  # capacity: path edges waiting for the writer. [1, 67108864]
  max_path_edges: 8192
  # the writer wakes once this many path edges wait. [1, 67108864]
  path_batch: 64
  # ...or after this long, so path memory reaches the flash anyway, milliseconds. [1, 3600000]
  flush_interval_ms: 1000
  # journal size limit on the pod's flash, bytes (0: none). [0, 9007199254740992]
  max_file_bytes: 0
  # the journal writer's SQLite memory, allocated at init, bytes (0: the process heap). [0, 1073741824]
  sqlite_heap_bytes: 8388608
  # shorter failed stretches are bridged by VO, not recorded, metres. [0, 10000]
  min_experience_m: 5
