fn main() {
    println!("lbm-server: under construction");
}
