name: kawasaki_experiment
