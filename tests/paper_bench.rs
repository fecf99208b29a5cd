//! The pure parts of `cargo bench --bench paper`, tested here (a bench without
//! the test harness runs no `#[test]`).

#[path = "../benches/paper/pareto.rs"]
mod pareto;

#[test]
fn the_pareto_front_leaves_out_dominated_points() {
    // (time, error): 1 and 3 are beaten by 0; 2 is the fastest; 4 the most accurate.
    let p = [(2.0, 0.5), (3.0, 0.6), (1.0, 0.9), (2.0, 0.7), (5.0, 0.1)];
    assert_eq!(pareto::front(&p), vec![2, 0, 4]);
    assert_eq!(pareto::front(&[]), Vec::<usize>::new());
    // A tie on both: only the first is kept.
    assert_eq!(pareto::front(&[(1.0, 1.0), (1.0, 1.0)]), vec![0]);
    // Equal time, the more accurate one wins.
    assert_eq!(pareto::front(&[(1.0, 0.5), (1.0, 0.2)]), vec![1]);
}
