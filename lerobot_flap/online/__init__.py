"""Online fine-tuning with planned subgoals (paper Sec. 3.3): the replay buffer and the loop."""
