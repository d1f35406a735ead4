"""What is solved: the model's constants, the scene, the solver options, initial stems, the discrete stem and the paper's scenes."""
