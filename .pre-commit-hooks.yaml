# pre-commit hooks of Chekhov (https://pre-commit.com): docs/ci.md says how to use them.
- id: qsp-compile-check
  name: qsp-compile check (plans validate, artifacts fresh)
  description: >-
    Every plans/NAME.yaml validates and build/NAME.qcp.h5 is that plan compiled now (same
    normalised plan, compiler and options); lists plans without an artifact and artifacts
    without a plan. Override args for other folders or --tubes/--method.
  entry: qsp-compile check
  language: python
  files: \.(ya?ml|qcp\.h5)$
  pass_filenames: false
  args: [--plans, plans, --artifacts, build]
