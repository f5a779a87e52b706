"""The paper's five experiments: runner, metrics, figures and report."""
