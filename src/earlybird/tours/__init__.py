"""Tours as the solvers and bounds build them: neighbour lists, visiting
orders (greedy, 2-opt, Or-opt, Christofides) and the candidate tours of
Sec. V-B (every contiguous subtour of an order within the battery)."""
