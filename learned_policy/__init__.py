"""The assembly MDP as a Gymnasium environment with legal-action masks, the masked DQN, its training,
evaluation and shipped checkpoints. Learns on the puzzle model only: never imports drivers or trees."""
