# TD3 (SB3), the paper's baseline, on the paper's tasks with Table 1's settings.
# Stock RL-Zoo reads it (--conf-file hyperparams/td3.yml, the envs from --gym-packages sb3_ad3).
#
# Values marked "Table 1" are the paper's ("Deep Reinforcement Learning with Adaptive Combined Critics",
# Table 1: LR 0.001, tau 0.01, gamma 0.9, Var_dr 0.9995 for every task); values the paper does not give are
# marked "our choice". The paper's evaluation protocol (every 500 updates, 100 test episodes of at most
# Table 1's Runout steps, undiscounted returns) is not a hyperparameter: RL-Zoo's --eval-freq 500
# --eval-episodes 100 --eval-env-kwargs max_episode_steps:<Runout> (docs/zoo.md).
#
# Counting: train_freq=1 and gradient_steps=1 (one update per env step) and learning_starts = buffer_size
# (Algorithm 1, line 9: learning starts when the replay memory R is full), so
#   n_timesteps = memory + Train_num        (Train_num = number of updates in Table 1).
# Exploration: sb3_ad3.DecayingNormalActionNoise, made and decayed per update by the callback entry
# sb3_ad3.NoiseDecayCallback (std, std_units, decay, min_std): RL-Zoo's noise_type/noise_std keys make a constant noise.

# Maze, 1 line of barriers: Table 1 Max_EPS 500, Runout 100, memory 10000, Train_num 800000
AD3/Maze1-v1:
  n_timesteps: 810000          # memory 10000 + Train_num 800000 updates
  policy: MlpPolicy
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  buffer_size: 10000           # Table 1: memory
  learning_starts: 10000       # learning starts when the memory is full (Algorithm 1)
  batch_size: 200              # Table 1: Batch
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  train_freq: 1                # Algorithm 1: one update per env step
  gradient_steps: 1            # Algorithm 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 10.0              # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.3           # our choice: floor of the decayed std, 0.3 x the half-range, best of 0/0.1/0.3 on Maze1 for UAD3, UDDPG, AD3 (Table 1 has none; 0 restores it)
  # A std of 10x the half-range saturates the action clip at first (mostly bang-bang
  # exploration): the paper's setting, kept; it falls below the half-range after ~4604 updates.
  env_kwargs:
    max_episode_steps: 500     # Table 1: Max_EPS, steps per training episode
  policy_delay: 2              # TD3's own default, not from the paper
  target_policy_noise: 0.2     # TD3's own default, not from the paper
  target_noise_clip: 0.5       # TD3's own default, not from the paper
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Maze, 2 lines of barriers: Table 1 Max_EPS 500, Runout 100, memory 10000, Train_num 800000
AD3/Maze2-v1:
  n_timesteps: 810000          # memory 10000 + Train_num 800000 updates
  policy: MlpPolicy
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  buffer_size: 10000           # Table 1: memory
  learning_starts: 10000       # learning starts when the memory is full (Algorithm 1)
  batch_size: 200              # Table 1: Batch
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  train_freq: 1                # Algorithm 1: one update per env step
  gradient_steps: 1            # Algorithm 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 10.0              # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.3           # our choice: floor of the decayed std, 0.3 x the half-range, best of 0/0.1/0.3 on Maze1 for UAD3, UDDPG, AD3 (Table 1 has none; 0 restores it)
  # A std of 10x the half-range saturates the action clip at first (mostly bang-bang
  # exploration): the paper's setting, kept; it falls below the half-range after ~4604 updates.
  env_kwargs:
    max_episode_steps: 500     # Table 1: Max_EPS, steps per training episode
  policy_delay: 2              # TD3's own default, not from the paper
  target_policy_noise: 0.2     # TD3's own default, not from the paper
  target_noise_clip: 0.5       # TD3's own default, not from the paper
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Maze, 3 lines of barriers: Table 1 Max_EPS 500, Runout 100, memory 10000, Train_num 800000
AD3/Maze3-v1:
  n_timesteps: 810000          # memory 10000 + Train_num 800000 updates
  policy: MlpPolicy
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  buffer_size: 10000           # Table 1: memory
  learning_starts: 10000       # learning starts when the memory is full (Algorithm 1)
  batch_size: 200              # Table 1: Batch
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  train_freq: 1                # Algorithm 1: one update per env step
  gradient_steps: 1            # Algorithm 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 10.0              # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.3           # our choice: floor of the decayed std, 0.3 x the half-range, best of 0/0.1/0.3 on Maze1 for UAD3, UDDPG, AD3 (Table 1 has none; 0 restores it)
  # A std of 10x the half-range saturates the action clip at first (mostly bang-bang
  # exploration): the paper's setting, kept; it falls below the half-range after ~4604 updates.
  env_kwargs:
    max_episode_steps: 500     # Table 1: Max_EPS, steps per training episode
  policy_delay: 2              # TD3's own default, not from the paper
  target_policy_noise: 0.2     # TD3's own default, not from the paper
  target_noise_clip: 0.5       # TD3's own default, not from the paper
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Robot arm, 2 sections: Table 1 Max_EPS 200, Runout 100, memory 30000, Train_num 800000
AD3/RobotArm2-v0: &RobotArm2
  n_timesteps: 830000          # memory 30000 + Train_num 800000 updates
  policy: MlpPolicy
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  buffer_size: 30000           # Table 1: memory
  learning_starts: 30000       # learning starts when the memory is full (Algorithm 1)
  batch_size: 200              # Table 1: Batch
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  train_freq: 1                # Algorithm 1: one update per env step
  gradient_steps: 1            # Algorithm 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 1.0               # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std equal to the half-range: much of the early noise is clipped (the paper's setting, kept).
  env_kwargs:
    max_episode_steps: 200     # Table 1: Max_EPS, steps per training episode
  policy_delay: 2              # TD3's own default, not from the paper
  target_policy_noise: 0.2     # TD3's own default, not from the paper
  target_noise_clip: 0.5       # TD3's own default, not from the paper
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Robot arm, 3 sections: Table 1 Max_EPS 200, Runout 100, memory 30000, Train_num 800000
AD3/RobotArm3-v0: &RobotArm3
  n_timesteps: 830000          # memory 30000 + Train_num 800000 updates
  policy: MlpPolicy
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  buffer_size: 30000           # Table 1: memory
  learning_starts: 30000       # learning starts when the memory is full (Algorithm 1)
  batch_size: 200              # Table 1: Batch
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  train_freq: 1                # Algorithm 1: one update per env step
  gradient_steps: 1            # Algorithm 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 1.0               # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std equal to the half-range: much of the early noise is clipped (the paper's setting, kept).
  env_kwargs:
    max_episode_steps: 200     # Table 1: Max_EPS, steps per training episode
  policy_delay: 2              # TD3's own default, not from the paper
  target_policy_noise: 0.2     # TD3's own default, not from the paper
  target_noise_clip: 0.5       # TD3's own default, not from the paper
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Robot arm, 4 sections: Table 1 Max_EPS 200, Runout 100, memory 30000, Train_num 800000
AD3/RobotArm4-v0: &RobotArm4
  n_timesteps: 830000          # memory 30000 + Train_num 800000 updates
  policy: MlpPolicy
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  buffer_size: 30000           # Table 1: memory
  learning_starts: 30000       # learning starts when the memory is full (Algorithm 1)
  batch_size: 200              # Table 1: Batch
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  train_freq: 1                # Algorithm 1: one update per env step
  gradient_steps: 1            # Algorithm 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 1.0               # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std equal to the half-range: much of the early noise is clipped (the paper's setting, kept).
  env_kwargs:
    max_episode_steps: 200     # Table 1: Max_EPS, steps per training episode
  policy_delay: 2              # TD3's own default, not from the paper
  target_policy_noise: 0.2     # TD3's own default, not from the paper
  target_noise_clip: 0.5       # TD3's own default, not from the paper
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Robot arm, 5 sections: Table 1 Max_EPS 200, Runout 100, memory 30000, Train_num 800000
AD3/RobotArm5-v0: &RobotArm5
  n_timesteps: 830000          # memory 30000 + Train_num 800000 updates
  policy: MlpPolicy
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  buffer_size: 30000           # Table 1: memory
  learning_starts: 30000       # learning starts when the memory is full (Algorithm 1)
  batch_size: 200              # Table 1: Batch
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  train_freq: 1                # Algorithm 1: one update per env step
  gradient_steps: 1            # Algorithm 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 1.0               # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std equal to the half-range: much of the early noise is clipped (the paper's setting, kept).
  env_kwargs:
    max_episode_steps: 200     # Table 1: Max_EPS, steps per training episode
  policy_delay: 2              # TD3's own default, not from the paper
  target_policy_noise: 0.2     # TD3's own default, not from the paper
  target_noise_clip: 0.5       # TD3's own default, not from the paper
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Robot arm, 6 sections: Table 1 Max_EPS 200, Runout 100, memory 30000, Train_num 800000
AD3/RobotArm6-v0: &RobotArm6
  n_timesteps: 830000          # memory 30000 + Train_num 800000 updates
  policy: MlpPolicy
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  buffer_size: 30000           # Table 1: memory
  learning_starts: 30000       # learning starts when the memory is full (Algorithm 1)
  batch_size: 200              # Table 1: Batch
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  train_freq: 1                # Algorithm 1: one update per env step
  gradient_steps: 1            # Algorithm 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 1.0               # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std equal to the half-range: much of the early noise is clipped (the paper's setting, kept).
  env_kwargs:
    max_episode_steps: 200     # Table 1: Max_EPS, steps per training episode
  policy_delay: 2              # TD3's own default, not from the paper
  target_policy_noise: 0.2     # TD3's own default, not from the paper
  target_noise_clip: 0.5       # TD3's own default, not from the paper
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Robot arm, 7 sections: Table 1 Max_EPS 200, Runout 100, memory 30000, Train_num 800000
AD3/RobotArm7-v0: &RobotArm7
  n_timesteps: 830000          # memory 30000 + Train_num 800000 updates
  policy: MlpPolicy
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  buffer_size: 30000           # Table 1: memory
  learning_starts: 30000       # learning starts when the memory is full (Algorithm 1)
  batch_size: 200              # Table 1: Batch
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  train_freq: 1                # Algorithm 1: one update per env step
  gradient_steps: 1            # Algorithm 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 1.0               # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std equal to the half-range: much of the early noise is clipped (the paper's setting, kept).
  env_kwargs:
    max_episode_steps: 200     # Table 1: Max_EPS, steps per training episode
  policy_delay: 2              # TD3's own default, not from the paper
  target_policy_noise: 0.2     # TD3's own default, not from the paper
  target_noise_clip: 0.5       # TD3's own default, not from the paper
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Cartpole (continuous force, revised reward): Table 1 Max_EPS 500, Runout 1000, memory 50000, Train_num 100000
AD3/CartPoleContinuous-v0:
  n_timesteps: 150000          # memory 50000 + Train_num 100000 updates
  policy: MlpPolicy
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  buffer_size: 50000           # Table 1: memory
  learning_starts: 50000       # learning starts when the memory is full (Algorithm 1)
  batch_size: 200              # Table 1: Batch
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  train_freq: 1                # Algorithm 1: one update per env step
  gradient_steps: 1            # Algorithm 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 10.0              # Table 1 "Initial variance", used as the std, in action units (actions in [-10, 10])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 1             # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std equal to the half-range: much of the early noise is clipped (the paper's setting, kept).
  env_kwargs:
    max_episode_steps: 500     # Table 1: Max_EPS, steps per training episode
  policy_delay: 2              # TD3's own default, not from the paper
  target_policy_noise: 0.2     # TD3's own default, not from the paper
  target_noise_clip: 0.5       # TD3's own default, not from the paper
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Acrobot (continuous torque): Table 1 Max_EPS 500, Runout 500, memory 10000, Train_num 800000
AD3/AcrobotContinuous-v0:
  n_timesteps: 810000          # memory 10000 + Train_num 800000 updates
  policy: MlpPolicy
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  buffer_size: 10000           # Table 1: memory
  learning_starts: 10000       # learning starts when the memory is full (Algorithm 1)
  batch_size: 200              # Table 1: Batch
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  train_freq: 1                # Algorithm 1: one update per env step
  gradient_steps: 1            # Algorithm 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 10.0              # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std of 10x the half-range saturates the action clip at first (mostly bang-bang
  # exploration): the paper's setting, kept; it falls below the half-range after ~4604 updates.
  env_kwargs:
    max_episode_steps: 500     # Table 1: Max_EPS, steps per training episode
  policy_delay: 2              # TD3's own default, not from the paper
  target_policy_noise: 0.2     # TD3's own default, not from the paper
  target_noise_clip: 0.5       # TD3's own default, not from the paper
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# MountainCar (gymnasium's continuous version): Table 1 Max_EPS 500, Runout 500, memory 10000, Train_num 800000
MountainCarContinuous-v0:
  n_timesteps: 810000          # memory 10000 + Train_num 800000 updates
  policy: MlpPolicy
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  buffer_size: 10000           # Table 1: memory
  learning_starts: 10000       # learning starts when the memory is full (Algorithm 1)
  batch_size: 200              # Table 1: Batch
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  train_freq: 1                # Algorithm 1: one update per env step
  gradient_steps: 1            # Algorithm 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 10.0              # Table 1 "Initial variance", used as the std, in action units (actions in [-1, 1])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.1           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std of 10x the half-range saturates the action clip at first (mostly bang-bang
  # exploration): the paper's setting, kept; it falls below the half-range after ~4604 updates.
  env_kwargs:
    max_episode_steps: 500     # Table 1: Max_EPS, steps per training episode
  policy_delay: 2              # TD3's own default, not from the paper
  target_policy_noise: 0.2     # TD3's own default, not from the paper
  target_noise_clip: 0.5       # TD3's own default, not from the paper
  policy_kwargs:
    net_arch: [400, 300]       # our choice: widths not in the text (SB3's TD3 default)

# Pendulum (gymnasium): Table 1 Max_EPS 200, Runout 100, memory 30000, Train_num 800000
Pendulum-v1:
  n_timesteps: 830000          # memory 30000 + Train_num 800000 updates
  policy: MlpPolicy
  learning_rate: 0.001         # Table 1: LR_a = LR_c
  buffer_size: 30000           # Table 1: memory
  learning_starts: 30000       # learning starts when the memory is full (Algorithm 1)
  batch_size: 200              # Table 1: Batch
  tau: 0.01                    # Table 1
  gamma: 0.9                   # Table 1
  train_freq: 1                # Algorithm 1: one update per env step
  gradient_steps: 1            # Algorithm 1
  callback:                    # Table 1: Gaussian exploration noise, clipped to the action bounds (sb3_ad3.NoiseDecayCallback)
    - sb3_ad3.NoiseDecayCallback:
        std: 10.0              # Table 1 "Initial variance", used as the std, in action units (actions in [-2, 2])
        std_units: action      # std and min_std in the env's action units (the table's convention)
        decay: 0.9995          # Table 1: Var_dr, the std is multiplied by it after every update
        min_std: 0.2           # our choice: floor of the decayed std, 0.1 x the half-range (a common VAR_MIN; not tuned on this task; Table 1 has none; 0 restores it)
  # A std of 5x the half-range saturates the action clip at first (mostly bang-bang
  # exploration): the paper's setting, kept; it falls below the half-range after ~3218 updates.
  env_kwargs:
    max_episode_steps: 200     # Table 1: Max_EPS, steps per training episode
  policy_delay: 2              # TD3's own default, not from the paper
  target_policy_noise: 0.2     # TD3's own default, not from the paper
  target_noise_clip: 0.5       # TD3's own default, not from the paper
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
