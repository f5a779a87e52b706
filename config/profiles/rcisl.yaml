# Profile `rcisl`: every option set as the paper's authors' MATLAB simulator sets it
# (github stevendaniluk/RCISL; line numbers at commit 9415a83, which produced the shipped
# results in config/anchors/; the statements were checked in the stored copies of
# core/PreferenceAdvice.m (e0de4ad), core/IndividualLearning.m (526dc0a) and
# core/Configuration.m). `preference-advice experiments --profile rcisl` runs the suite under
# it; `preference-advice study divergences` switches each option alone (docs/profiles.md).
# World-side divergences (what the rays see, robots that keep acting when done, the carried
# item's angle) are the `arena` section below (config/arena.yaml documents each).
learner:
  # core/QLearning.m:107,153,212 with core/Configuration.m:186-187 (IL.QL.alpha_max = 1.0,
  # IL.QL.alpha_rate = 1.0): alpha = 1/(1 + n(s, a)), n = exp_table(s, a) before this update.
  alpha_visits: rcisl
  # core/IndividualLearning.m Policy (GLIE tau uses sum(experience), the updates of s) and
  # core/PreferenceAdvice.m getAdvice (v = max(1, sum(experience)) for eq 17 and the meta state).
  visit_count: updates
  # core/IndividualLearning.m:566: utility_vals(utility_vals == 0) = total_utility.*0.05
  untried_fill: 0.05
preference_advice:
  # core/PreferenceAdvice.m:372-373: p_a_new = eps + sign(K_hat).*sqrt((1 - eps)*abs(K_hat)),
  # after the advice loop, so at every step of a Preference Advice robot.
  flatten_eq11: true
  # core/PreferenceAdvice.m:467 (formState): K_m_bar = (K_m_norm >= K_o_norm)
  strict_confidence: false
  # core/PreferenceAdvice.m:235 (K_o_norm computed once), :293-297 (delta_K = K_hat_norm -
  # K_o_norm), :312 and :323 (skip / cease reward (1 + K_o_norm)^2)
  reward_baseline: initial
  # core/PreferenceAdvice.m getAdvice / formState: K_hat_norm = sqrt((1/(1 - eps))*sum(abs(K_hat)))
  psi_hat: k_hat
  # core/PreferenceAdvice.m:279-281: K_o_unit = max(0, K_o/|K_o|), K_m_unit = max(0, ...), beta
  clip_similarity: true
  # core/QLearning.m (the meta-MDP's QLearning object, Configuration.m advice.QL.alpha_max =
  # alpha_rate = 1.0): 1/(1 + earlier updates); the paper profile has the same value.
  meta_alpha: earlier
advice_exchange:
  # core/AdviceExchange.m:152,160: q_ep accumulates the adviser's Q(s, a) when advice is used
  q_ep_source: adviser
arena:
  # core/IndividualLearning.m:314-425: the rays test obstacles, rough terrain and walls only
  rays_detect_items: false
  rays_detect_robots: false
  # core/ExecutiveSimulation.m:113-114, Robot.m:90-116: robots keep acting after their return
  done_robots_act: true
  # core/IndividualLearning.m:296-304: carried item at the robot, angle atan2(0, 0) - heading
  carried_item_angle: world_x
  # core/IndividualLearning.m getStateVector, the ray loop: outside the terrain, a ray whose
  # direction has a negative dot product with the robot-to-terrain vector hits `continue`,
  # which skips the wall test and the ray's state entries too: they keep their initial 0
  # (distance bin 0, rigid), whatever the ray hits
  rays_behind_terrain: blank
  # same loop: with no obstacle or terrain hit, the range is |clip(end point) - pose|, end
  # point = pose + max_dist (cos, sin), clipped to [0, world_width] x [0, world_height]
  wall_range: clipped_end
  # same loop: a robot within terrain_size / 2 of the terrain's centre reads range 0, terrain
  rays_in_terrain: terrain
