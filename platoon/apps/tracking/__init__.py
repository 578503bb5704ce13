"""Chapter 3: time-varying group formation tracking of subgroups and targets."""
