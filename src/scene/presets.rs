pub fn build(_n: &str) -> crate::Result<crate::Scene> {
    todo!()
}
