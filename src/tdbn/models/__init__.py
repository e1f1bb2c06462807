"""The models: the block-sparse Gaussian RBM, the CRBM over its hidden states, the generator, loading trained ones."""
