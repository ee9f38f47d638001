# The paper's two paths over a finer grid than §6.2, every error source on, three seeds:
# 2 paths x 3 orders x 4 cycle times x 4 feedrates x 3 seeds = 288 runs.
name: paper-grid
task: [paper-line, paper-arc]
machine: paper
errors: on
parameters:
  order: [1, 3, 5]
  T_p_ms: {from: 5, to: 20, step: 5}
  feed_m_min: {from: 30, to: 60, num: 4}
seeds: 3
