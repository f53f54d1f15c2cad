## MATLAB's probor as an aggregation: the toolkit passes one row per rule, one column per point;
## the rows are folded in rule order with a + b - a b.
function y = qfi_agg_probor (m)
  y = m(1, :);
  for k = 2 : rows (m)
    y = y + m(k, :) - y .* m(k, :);
  endfor
endfunction
