# The Consistency-Policy baseline: one student jump from t = T (NFE 1).
sampler:
  type: consistency
