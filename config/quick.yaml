# The `quick` profile = config/config.yaml's defaults (every figure on 2 cores in minutes).
profile: quick
