algorithm: lm
linear_solver: dense
max_iterations: 50
function_tolerance: 1.0e-10
