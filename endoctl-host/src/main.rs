//! `endoctl-host`: the station binary (see the library's docs).

fn main() {
    println!("endoctl-host");
}
