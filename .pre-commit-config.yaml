# The checks that run before each commit (`pre-commit install` once, in the course's venv) and
# in CI (.ci/run: `pre-commit run --all-files`). Local hooks: they run the ruff and nbstripout
# pinned in environment.txt, so a commit, CI and a learner's `ruff check` agree, and no hook is
# downloaded from the network.
repos:
  - repo: local
    hooks:
      - id: nbstripout
        name: notebooks are committed without outputs (nbstripout)
        # --keep-id: the cells keep their ids (nbstripout would renumber them, a noisy diff)
        entry: nbstripout --keep-id
        language: system
        files: \.ipynb$
        # the site's executed lessons keep their outputs (python -m dqn_lessons site)
        exclude: ^site/executed/
      - id: ruff-check
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi, jupyter]
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check --force-exclude
        language: system
        types_or: [python, pyi, jupyter]
