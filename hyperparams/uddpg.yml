# UDDPG (DDPG's update on IID virtual agents, the unbiased baseline) on the paper's tasks.
#
# Values marked "Table 1" are the paper's ("Deep Reinforcement Learning with Adaptive Combined Critics",
# Table 1: LR 0.001, tau 0.01, gamma 0.9, Var_dr 0.9995 for every task); values the paper does not give are
# marked "our choice". The paper's evaluation protocol (every 500 updates, 100 test episodes of at most
# Table 1's Runout steps, undiscounted returns) is not a hyperparameter: RL-Zoo's --eval-freq 500
# --eval-episodes 100 --eval-env-kwargs max_episode_steps:<Runout> (docs/zoo.md).
#
# Counting: one iteration samples n_samples = Table 1 "Sample" IID states (virtual agents), steps each once
# and does one update on those transitions; it counts n_samples timesteps, so
#   n_timesteps = Train_num * n_samples     (Train_num = number of updates in Table 1).
# There is no replay memory (no buffer_size, batch_size, learning_starts) and no training episode: the env
# is used for its spaces and for evaluation only, so Table 1's Max_EPS does not apply. --eval-freq and
# --save-freq count iterations (= updates). Exploration: sb3_ad3.DecayingNormalActionNoise,
# made by the callback entry sb3_ad3.NoiseDecayCallback, decayed per update.

# Maze, 1 line of barriers: Table 1 Runout 100, Train_num 800000
AD3/Maze1-v1:
  n_timesteps: 160000000       # Train_num 800000 updates x Sample 200
  policy: MlpPolicy
  n_samples: 200               # Table 1: Sample, virtual agents per update
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 10.0              # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.3           # our choice: floor of the decayed std, 0.3 x the half-range, best of 0/0.1/0.3 on Maze1 for UAD3, UDDPG, AD3 (Table 1 has none; 0 restores it)
  # A std of 10x the half-range saturates the action clip at first (mostly bang-bang
  # exploration): the paper's setting, kept; it falls below the half-range after ~4604 updates.
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Maze, 2 lines of barriers: Table 1 Runout 100, Train_num 800000
AD3/Maze2-v1:
  n_timesteps: 160000000       # Train_num 800000 updates x Sample 200
  policy: MlpPolicy
  n_samples: 200               # Table 1: Sample, virtual agents per update
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 10.0              # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.3           # our choice: floor of the decayed std, 0.3 x the half-range, best of 0/0.1/0.3 on Maze1 for UAD3, UDDPG, AD3 (Table 1 has none; 0 restores it)
  # A std of 10x the half-range saturates the action clip at first (mostly bang-bang
  # exploration): the paper's setting, kept; it falls below the half-range after ~4604 updates.
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Maze, 3 lines of barriers: Table 1 Runout 100, Train_num 800000
AD3/Maze3-v1:
  n_timesteps: 160000000       # Train_num 800000 updates x Sample 200
  policy: MlpPolicy
  n_samples: 200               # Table 1: Sample, virtual agents per update
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 10.0              # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.3           # our choice: floor of the decayed std, 0.3 x the half-range, best of 0/0.1/0.3 on Maze1 for UAD3, UDDPG, AD3 (Table 1 has none; 0 restores it)
  # A std of 10x the half-range saturates the action clip at first (mostly bang-bang
  # exploration): the paper's setting, kept; it falls below the half-range after ~4604 updates.
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Robot arm, 2 sections: Table 1 Runout 100, Train_num 800000
AD3/RobotArm2-v0: &RobotArm2
  n_timesteps: 160000000       # Train_num 800000 updates x Sample 200
  policy: MlpPolicy
  n_samples: 200               # Table 1: Sample, virtual agents per update
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 1.0               # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std equal to the half-range: much of the early noise is clipped (the paper's setting, kept).
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Robot arm, 3 sections: Table 1 Runout 100, Train_num 800000
AD3/RobotArm3-v0: &RobotArm3
  n_timesteps: 160000000       # Train_num 800000 updates x Sample 200
  policy: MlpPolicy
  n_samples: 200               # Table 1: Sample, virtual agents per update
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 1.0               # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std equal to the half-range: much of the early noise is clipped (the paper's setting, kept).
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Robot arm, 4 sections: Table 1 Runout 100, Train_num 800000
AD3/RobotArm4-v0: &RobotArm4
  n_timesteps: 160000000       # Train_num 800000 updates x Sample 200
  policy: MlpPolicy
  n_samples: 200               # Table 1: Sample, virtual agents per update
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 1.0               # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std equal to the half-range: much of the early noise is clipped (the paper's setting, kept).
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Robot arm, 5 sections: Table 1 Runout 100, Train_num 800000
AD3/RobotArm5-v0: &RobotArm5
  n_timesteps: 160000000       # Train_num 800000 updates x Sample 200
  policy: MlpPolicy
  n_samples: 200               # Table 1: Sample, virtual agents per update
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 1.0               # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std equal to the half-range: much of the early noise is clipped (the paper's setting, kept).
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Robot arm, 6 sections: Table 1 Runout 100, Train_num 800000
AD3/RobotArm6-v0: &RobotArm6
  n_timesteps: 160000000       # Train_num 800000 updates x Sample 200
  policy: MlpPolicy
  n_samples: 200               # Table 1: Sample, virtual agents per update
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 1.0               # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std equal to the half-range: much of the early noise is clipped (the paper's setting, kept).
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Robot arm, 7 sections: Table 1 Runout 100, Train_num 800000
AD3/RobotArm7-v0: &RobotArm7
  n_timesteps: 160000000       # Train_num 800000 updates x Sample 200
  policy: MlpPolicy
  n_samples: 200               # Table 1: Sample, virtual agents per update
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 1.0               # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std equal to the half-range: much of the early noise is clipped (the paper's setting, kept).
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Cartpole (continuous force, revised reward): Table 1 Runout 1000, Train_num 100000
AD3/CartPoleContinuous-v0:
  n_timesteps: 20000000        # Train_num 100000 updates x Sample 200
  policy: MlpPolicy
  n_samples: 200               # Table 1: Sample, virtual agents per update
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 10.0              # Table 1 "Initial variance", used as the std, in action units (actions in [-10, 10])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 1             # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std equal to the half-range: much of the early noise is clipped (the paper's setting, kept).
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Acrobot (continuous torque): Table 1 Runout 500, Train_num 800000
AD3/AcrobotContinuous-v0:
  n_timesteps: 160000000       # Train_num 800000 updates x Sample 200
  policy: MlpPolicy
  n_samples: 200               # Table 1: Sample, virtual agents per update
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 10.0              # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std of 10x the half-range saturates the action clip at first (mostly bang-bang
  # exploration): the paper's setting, kept; it falls below the half-range after ~4604 updates.
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# MountainCar (gymnasium's continuous version): Table 1 Runout 500, Train_num 800000
MountainCarContinuous-v0:
  n_timesteps: 160000000       # Train_num 800000 updates x Sample 200
  policy: MlpPolicy
  n_samples: 200               # Table 1: Sample, virtual agents per update
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 10.0              # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std of 10x the half-range saturates the action clip at first (mostly bang-bang
  # exploration): the paper's setting, kept; it falls below the half-range after ~4604 updates.
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Pendulum (gymnasium): Table 1 Runout 100, Train_num 800000
Pendulum-v1:
  n_timesteps: 160000000       # Train_num 800000 updates x Sample 200
  policy: MlpPolicy
  n_samples: 200               # Table 1: Sample, virtual agents per update
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 10.0              # Table 1 "Initial variance", used as the std, in action units (actions in [-2, 2])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.2           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std of 5x the half-range saturates the action clip at first (mostly bang-bang
  # exploration): the paper's setting, kept; it falls below the half-range after ~3218 updates.
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Robot arm v1 (AD3/RobotArm{n}-v1): Table 1's entries above, unchanged. v1 differs from v0 in the env alone,
# its goal box of side 0.2 (the public robot-arm tutorial's; v0: 0.1, ours), docs/environments.md.
AD3/RobotArm2-v1: *RobotArm2
AD3/RobotArm3-v1: *RobotArm3
AD3/RobotArm4-v1: *RobotArm4
AD3/RobotArm5-v1: *RobotArm5
AD3/RobotArm6-v1: *RobotArm6
AD3/RobotArm7-v1: *RobotArm7
