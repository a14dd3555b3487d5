# Shared by the benchmark scripts (sourced): statistics over a list of numbers.
# median V...: the middle value (the mean of the two middle ones for an even count), unformatted.
median() { printf '%s\n' "$@" | sort -g | awk '{ v[NR] = $1 } END { printf "%.6g", (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
# mean V...
mean() { printf '%s\n' "$@" | awk '{ s += $1 } END { printf "%.6g", s / NR }'; }
