# Profile `paper`: the paper as written (sections 3 and 4), the default of every run.
# It states each option on which the authors' code (config/profiles/rcisl.yaml) differs, with
# the paper's reading; everything else comes from config/*.yaml as it is (and those files
# hold exactly these values, so running without --profile is running this profile; a test
# checks it). Where the paper is silent the choice is RCISL's (docs/profiles.md says why).
learner:
  alpha_visits: state       # sec 4: alpha = 1/(1 + v_t(s))^sigma, v_t(s) the visits to s, sigma 0.9
  visit_count: visits       # sec 3.2: v_t(s) = visits to s up to time t (the current one counted)
  untried_fill: 0.0         # eq 6: Boltzmann over Q(s, a) as it is
preference_advice:
  flatten_eq11: false       # eq 11: eps + sign(k) sqrt(|k|), only when advice is accepted
  strict_confidence: true   # sec 3.3: psi_m > psi_o
  reward_baseline: running  # eq 20: psi_o of the decision's meta state s_A
  psi_hat: eq11             # sec 3.3: psi_hat = eq 19 of eq 11's probabilities
  clip_similarity: false    # eq 21: beta signed ("can be negative when ... oppose")
  meta_alpha: earlier       # silent (eq 4, no alpha given): RCISL's 1/(1 + earlier updates)
advice_exchange:
  q_ep_source: adviser      # silent (Nunes & Oliveira's q_ep): RCISL's, the adviser's Q
arena:
  rays_detect_items: true       # sec 4: "rigid obstacles, walls, and items (other than the one
                                # the robot is aiming at) are treated as the same type"
  rays_detect_robots: true      # silent: other robots are rigid obstacles to the rays (notes)
  done_robots_act: false        # notes: a robot whose item is returned takes no more actions
  carried_item_angle: ahead     # notes: while carrying, the item is at bin 0, sector 0
  rays_behind_terrain: sense    # s4: every ray reports the first obstacle, terrain or wall it hits
  wall_range: exact             # s4: the distance to what the ray hits
  rays_in_terrain: see_through  # silent: the terrain a rugged robot stands on is not an obstacle ahead
