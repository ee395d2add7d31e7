"""Prints the cost of one fuzzy inference (both defuzzifications, and scikit-fuzzy's).

Run: python benchmarks/fuzzy_speed.py   (no assertions: these machines are noisy)
"""

import timeit

import numpy as np

from avic_drake.control.fuzzy import LABELS, FuzzyDampingInference, FuzzyParams, load_rule_table


def _skfuzzy_simulation():
    import skfuzzy as fuzz
    from skfuzzy import control

    universe = np.linspace(-3, 3, 601)
    error = control.Antecedent(universe, "e")
    rate = control.Antecedent(universe, "ec")
    damping = control.Consequent(universe, "db", defuzzify_method="centroid")
    for j, label in enumerate(LABELS):
        peak = j - 3.0
        for variable in (error, rate, damping):
            variable[label] = fuzz.trimf(universe, [peak - 1, peak, peak + 1])
    table = load_rule_table()
    rules = [
        control.Rule(error[LABELS[r]] & rate[LABELS[c]], damping[LABELS[table[r, c] + 3]])
        for r in range(7)
        for c in range(7)
    ]
    return control.ControlSystemSimulation(control.ControlSystem(rules))


def main() -> None:
    for method in ("weighted_average", "centroid"):
        inference = FuzzyDampingInference(FuzzyParams(defuzzification=method))
        n = 20000
        seconds = min(timeit.repeat(lambda inference=inference: inference(-1.3, 250.0), number=n))
        print(f"avic_drake {method:<17} {seconds / n * 1e6:8.2f} us per inference")
    try:
        simulation = _skfuzzy_simulation()
    except ImportError:
        print("scikit-fuzzy not installed (pip install -e '.[dev]')")
        return

    inputs = iter(np.random.default_rng(0).uniform(-3, 3, size=(1000, 2)))

    def once() -> None:  # fresh inputs each call: skfuzzy caches repeated ones
        simulation.input["e"], simulation.input["ec"] = next(inputs)
        simulation.compute()

    seconds = min(timeit.repeat(once, number=20, repeat=3))
    print(f"scikit-fuzzy centroid          {seconds / 20 * 1e6:8.0f} us per inference")


if __name__ == "__main__":
    main()
